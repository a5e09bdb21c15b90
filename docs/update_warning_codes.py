"""Regenerate the README's table of warning codes from ``minefinder.inversion.codes.WARNING_CODES``.

Run ``python docs/update_warning_codes.py`` after adding or changing a code; ``--check`` exits 1 if the README
is out of date (the test suite runs that check).
"""

from __future__ import annotations

import sys
from readme_block import update_block

START, END = "<!-- warning-codes:start -->", "<!-- warning-codes:end -->"


def table() -> str:
    """The Markdown table: one row per code, in the table's order (warnings and notes side by side)."""
    from minefinder.inversion.codes import WARNING_CODES

    rows = [START, "", "| code | severity | meaning |", "|---|---|---|"]
    rows += [f"| `{code}` | {kind.severity} | {_cell(kind.meaning)} |" for code, kind in WARNING_CODES.items()]
    rows += ["", END]
    return "\n".join(rows)


def _cell(text: str) -> str:
    """``text`` safe inside a Markdown table cell."""
    return text.replace("|", "\\|")


def main() -> int:
    return update_block(START, END, table(), "table of warning codes", "update_warning_codes.py",
                        "--check" in sys.argv)


if __name__ == "__main__":
    sys.exit(main())
