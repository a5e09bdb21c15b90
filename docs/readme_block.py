"""Replace (or, with ``--check``, compare) one generated block of the README between its two markers.

Shared by the scripts in this folder that keep a README section in step with the code.
"""

from __future__ import annotations

import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def update_block(start: str, end: str, block: str, what: str, script: str, check: bool) -> int:
    """Write ``block`` (markers included) over the README's block between ``start`` and ``end``.

    Returns 0 when written or current, 1 when ``check`` finds it out of date, 2 when the markers are missing.
    """
    text = README.read_text(encoding="utf-8")
    if start not in text or end not in text:
        print(f"{README}: markers {start} / {end} not found", file=sys.stderr)
        return 2
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    new = head + block + tail
    if check:
        if new != text:
            print(f"README.md's {what} is out of date: run python docs/{script}", file=sys.stderr)
            return 1
        return 0
    README.write_text(new, encoding="utf-8")
    return 0
