"""One TOML table of a scene into its dataclass, with errors naming the table."""

from __future__ import annotations

from dataclasses import fields

from ..base.errors import SceneError
from ..base.validate import shown_key


def build_section(klass, section: str, data):
    """``klass(**data)`` for the TOML table ``[section]``; unknown keys and bad values are a
    :class:`SceneError` naming ``section`` (``impurity[3].mass``, not ``impurity.mass``)."""
    if not isinstance(data, dict):
        raise SceneError(f"[{section}] must be a table")
    names = {f.name for f in fields(klass)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise SceneError(f"unknown key {section}.{shown_key(unknown[0])} (known: {', '.join(sorted(names))})")
    try:
        return klass(**data)
    except SceneError as exc:
        msg = str(exc)
        if section.startswith("impurity[") and msg.startswith("impurity."):
            msg = section + msg[len("impurity"):]
        raise SceneError(msg) from None
