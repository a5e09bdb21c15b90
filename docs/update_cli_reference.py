"""Regenerate the README's command-line reference from the app's own ``--help`` output.

Run ``python docs/update_cli_reference.py`` after changing a command; ``--check`` exits 1 if the README is out
of date (the test suite runs that check).
"""

from __future__ import annotations

import os
import subprocess
import sys

from readme_block import update_block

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


#: Prints each command's ``--help`` (one per line of argument lists on stdin), separated by a NUL line, in one
#: process: the same text as one process per command, without paying the import once per command.
_HELPS = """
import contextlib, io, json, sys
from minefinder.cli import run
for line in sys.stdin:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        run(json.loads(line) + ["--help"])
    sys.stdout.write(out.getvalue().rstrip() + "\\n\\0\\n")
"""


def help_texts(paths: list[list[str]]) -> list[str]:
    """The ``--help`` output of each command in ``paths`` (a terminal of 100 columns, no colour)."""
    import json

    env = dict(os.environ, COLUMNS="100", TERM="dumb", NO_COLOR="1")
    res = subprocess.run([sys.executable, "-c", _HELPS], input="".join(json.dumps(a) + "\n" for a in paths),
                         capture_output=True, text=True, env=env, check=True)
    texts = res.stdout.split("\n\0\n")[:-1]
    if len(texts) != len(paths):
        raise RuntimeError(f"expected {len(paths)} help texts, got {len(texts)}: {res.stderr[-500:]}")
    return texts


def reference() -> str:
    parts = [START, ""]
    paths = command_paths()
    for args, text in zip(paths, help_texts(paths)):
        parts += [f"### `{' '.join(['minefinder', *args])}`", "", "```", text, "```", ""]
    parts.append(END)
    return "\n".join(parts)


def main() -> int:
    return update_block(START, END, reference(), "CLI reference", "update_cli_reference.py", "--check" in sys.argv)


if __name__ == "__main__":
    sys.exit(main())
