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
    return update_block(START, END, reference(), "CLI reference", "update_cli_reference.py", "--check" in sys.argv)


if __name__ == "__main__":
    sys.exit(main())
