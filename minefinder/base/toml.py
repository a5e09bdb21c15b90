"""TOML in and out: reading files into mappings with one-line typed errors, and writing values and tables."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import fields

from .limits import MAX_TOML_BYTES, read_regular
from .validate import shown


def read_toml_file(path, what: str, error: type[Exception]) -> dict:
    """Parse the TOML file ``path``; a missing, non-regular (device, FIFO), oversized (above
    :data:`~minefinder.base.limits.MAX_TOML_BYTES`), unreadable, non-UTF-8 or malformed file raises ``error``
    naming ``what`` and the file."""
    raw = read_regular(path, MAX_TOML_BYTES, f"{what} file", error)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise error(f"{what} file {shown(str(path), 200)} is not UTF-8 text") from None
    return read_toml_text(text, f"{what} file {shown(str(path), 200)}", error)


def read_toml_text(text: str, what: str, error: type[Exception]) -> dict:
    """Parse TOML ``text`` (a leading byte-order mark is ignored); malformed text raises ``error``."""
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} is not valid TOML: {shown(str(exc), 200)[1:-1]}") from None
    except RecursionError:
        raise error(f"{what} is not valid TOML: nested too deeply") from None


def dataclass_table(obj) -> dict:
    """A dataclass's fields as a TOML table mapping, fields that are None (optional and unset) left out."""
    return {f.name: getattr(obj, f.name) for f in fields(obj) if getattr(obj, f.name) is not None}


def toml_value(v) -> str:
    """One TOML value: string (escaped), bool, integer, float (``inf``/``nan`` spelled as TOML does), array."""
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)   # JSON string escapes are TOML basic-string escapes
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    raise TypeError(f"no TOML form for {type(v).__name__}")


def toml_inline(mapping: dict) -> str:
    """A mapping of scalars and arrays as one TOML inline table ``{ k = v, ... }``."""
    return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in mapping.items()) + " }"


def toml_tables(name: str, mapping: dict, *, array_item: bool = False) -> list[str]:
    """TOML lines of a nested mapping under table ``name``: scalars and arrays first, then sub-tables and
    arrays of tables (``[[name.key]]``)."""
    lines = [f"[[{name}]]" if array_item else f"[{name}]"]
    subs = []
    for k, v in mapping.items():
        if isinstance(v, dict):
            subs.append((k, v))
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, dict) for x in v):
            subs.append((k, list(v)))
        else:
            lines.append(f"{k} = {toml_value(v)}")
    lines.append("")
    for k, v in subs:
        if isinstance(v, dict):
            lines += toml_tables(f"{name}.{k}", v)
        else:
            for item in v:
                lines += toml_tables(f"{name}.{k}", item, array_item=True)
    return lines
