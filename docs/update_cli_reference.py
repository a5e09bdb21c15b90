"""Regenerate the README's command-line reference from the app's own ``--help`` output.

Run ``python docs/update_cli_reference.py`` after changing a command; ``--check`` exits 1 if the README is out
of date (the test suite runs that check).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"
START, END = "<!-- cli-reference:start -->", "<!-- cli-reference:end -->"


def command_paths() -> list[list[str]]:
    """Every command and sub-command of the app, as argument lists."""
    import typer.main

    from minefinder.cli import app

    root = typer.main.get_command(app)
    out = []

    def walk(cmd, prefix):
        subs = getattr(cmd, "commands", None)
        if subs:
            for name in subs:
                walk(subs[name], prefix + [name])
        else:
            out.append(prefix)

    walk(root, [])
    return [[]] + out


def help_text(args: list[str]) -> str:
    env = dict(os.environ, COLUMNS="100", TERM="dumb", NO_COLOR="1")
    code = "import sys; from minefinder.cli import run; sys.exit(run(sys.argv[1:]))"
    res = subprocess.run([sys.executable, "-c", code, *args, "--help"], capture_output=True, text=True, env=env,
                         check=True)
    return res.stdout.rstrip()


def reference() -> str:
    parts = [START, ""]
    for args in command_paths():
        parts += [f"### `{' '.join(['minefinder', *args])}`", "", "```", help_text(args), "```", ""]
    parts.append(END)
    return "\n".join(parts)


def main() -> int:
    text = README.read_text(encoding="utf-8")
    if START not in text or END not in text:
        print(f"{README}: markers {START} / {END} not found", file=sys.stderr)
        return 2
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    new = head + reference() + tail
    if "--check" in sys.argv:
        if new != text:
            print("README.md's CLI reference is out of date: run python docs/update_cli_reference.py",
                  file=sys.stderr)
            return 1
        return 0
    README.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
