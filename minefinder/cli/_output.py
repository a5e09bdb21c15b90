"""Output helpers shared by the commands: messages on stderr, JSON on stdout."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path


def err(message: str) -> None:
    """Write a message line to stderr."""
    print(message, file=sys.stderr)


def gib(value: float | None) -> float | None:
    """A ``--max-memory`` value in GiB as bytes (None stays None: the default limit)."""
    from ..base.validate import positive

    return None if value is None else positive(value, "max memory (GiB)", parameter="max_memory") * 2.0**30


def emit_json(obj) -> None:
    """Write one JSON object to stdout (non-finite numbers become ``null``: strict JSON)."""
    print(json.dumps(_finite(obj), indent=2, default=_json_default, allow_nan=False))


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _json_default(o):
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return _finite(float(o))
    if isinstance(o, np.ndarray):
        return _finite(o.tolist())
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
