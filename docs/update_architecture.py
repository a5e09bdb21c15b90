"""Regenerate the README's module tree (Architecture section) from the package's own folders and docstrings.

Run ``python docs/update_architecture.py`` after adding, moving or re-describing a module; ``--check`` exits 1
if the README is out of date (the test suite runs that check). Each line is a module and the first sentence
of its docstring; folders come in the order of their layer (tests/test_architecture.py's LAYERS).
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

from readme_block import update_block

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "minefinder"
START, END = "<!-- architecture:start -->", "<!-- architecture:end -->"
#: Folders in the order of their layers (base lowest); a folder missing here is listed last.
ORDER = ["base", "physics", "scene", "forward", "echo", "io", "tables", "calibrate", "inversion", "plotting",
         "bench", "survey", "pod", "cli"]
WIDTH = 116


def summary(path: Path) -> str:
    """The first sentence of the module's docstring, on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    first = " ".join(doc.strip().split("\n\n")[0].split())
    first = re.sub(r":mod:`~?([^`]+)`", r"\1", first)
    first = re.sub(r":[a-z]+:`~?([^`]+)`", lambda m: m.group(1).split(".")[-1], first)   # :func:`~a.b` -> b
    first = first.replace("``", "")
    return first.split(". ")[0].rstrip(".") + "."


def tree() -> str:
    lines = [START, "", "```text", "minefinder/"]
    flat = sorted(p for p in PACKAGE.glob("*.py"))
    folders = sorted((p for p in PACKAGE.iterdir() if (p / "__init__.py").exists()),
                     key=lambda p: (ORDER.index(p.name) if p.name in ORDER else len(ORDER), p.name))
    def line(indent: str, name: str, text: str) -> str:
        head = f"{indent}{name:<{26 - len(indent)}} "
        room = WIDTH - len(head)
        return (head + (text if len(text) <= room else text[: room - 1] + "…")).rstrip()
    for p in flat:
        lines.append(line("  ", p.name, summary(p)))
    for folder in folders:
        lines.append(line("  ", folder.name + "/", summary(folder / "__init__.py")))
        for p in sorted(folder.glob("*.py")):
            if p.name != "__init__.py":
                lines.append(line("    ", p.name, summary(p)))
    lines += ["```", "", END]
    return "\n".join(lines)


def main() -> int:
    return update_block(START, END, tree(), "module tree", "update_architecture.py", "--check" in sys.argv)


if __name__ == "__main__":
    sys.exit(main())
