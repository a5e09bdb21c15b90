"""The package's architecture, checked from its source: layers import only downward, nothing imports the CLI,
no dynamic imports or search-path tricks, no oversized modules.

The layer table is the README's "Architecture" section; a new module must be given a layer here.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "minefinder"

#: Layer of each top-level module or subpackage of ``minefinder`` (higher layers may import lower ones).
LAYERS = {
    "__init__": 0, "errors": 0, "_atomic": 0, "_validate": 0, "_toml": 0, "_limits": 0,
    "units": 1, "scales": 1, "materials": 1, "equilibrium": 1,
    "scene": 2, "_scene_materials": 2, "_scene_disorder": 2,
    "forward": 3, "simulate": 3,
    "echo": 4, "signal_io": 4, "_signal_checks": 4, "_signal_csv": 4, "_signal_npz": 4, "snapshots": 4, "records": 4,
    "tables": 5, "table_model": 5, "table_laws": 5, "_table_checks": 5,
    "calibrate": 6,
    "inversion": 7,
    "plotting": 8,
    "bench": 9,
    "cli": 10, "__main__": 10,
}
LAYER_NAMES = {0: "base", 1: "physics", 2: "scene", 3: "forward", 4: "echo and signal I/O", 5: "tables",
               6: "calibrate", 7: "inversion", 8: "plotting", 9: "bench", 10: "cli"}
MAX_LINES = 500
FLAG = re.compile(r"(^|[\s(`'\"])--[a-z]")


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _unit(path: Path) -> str:
    """The top-level module or subpackage a file belongs to (``forward/model.py`` → ``forward``)."""
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _dotted(path: Path) -> list[str]:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = ["minefinder", *rel.parts]
    return parts[:-1] if parts[-1] == "__init__" else parts


def _imported_units(path: Path) -> set[tuple[str, int]]:
    """``(unit, line)`` of every minefinder module that ``path`` imports (absolute or relative)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _dotted(path)
    package = here if path.name == "__init__.py" else here[:-1]
    out = set()
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name.split(".") for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = base + (node.module.split(".") if node.module else [])
                if node.module:
                    targets = [mod]
                else:
                    targets = [mod + [a.name] for a in node.names]
            elif node.module:
                targets = [node.module.split(".") + [a.name] for a in node.names]
        for t in targets:
            if t and t[0] == "minefinder" and len(t) > 1 and t[1] in LAYERS:
                out.add((t[1], node.lineno))
    return out


def test_every_module_has_a_layer():
    missing = sorted({_unit(p) for p in _modules()} - set(LAYERS))
    assert not missing, f"give these modules a layer in tests/test_architecture.py and the README: {missing}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    unit = _unit(path)
    layer = LAYERS[unit]
    bad = []
    for target, line in sorted(_imported_units(path)):
        if target == unit:
            continue
        if (target == "cli" and unit != "__main__") or LAYERS[target] > layer:
            bad.append(f"line {line}: {unit} ({LAYER_NAMES[layer]}) imports {target} "
                       f"({LAYER_NAMES[LAYERS[target]]})")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_dynamic_imports_or_path_tricks(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id in ("__import__", "__path__"):
            pytest.fail(f"{path.name}:{node.lineno} uses {node.id}")
        if isinstance(node, ast.Attribute) and node.attr in ("import_module", "__path__"):
            pytest.fail(f"{path.name}:{node.lineno} uses .{node.attr}")
        if isinstance(node, ast.Attribute) and node.attr == "path" and isinstance(node.value, ast.Name) \
                and node.value.id == "sys":
            pytest.fail(f"{path.name}:{node.lineno} touches sys.path")


def test_library_draws_no_progress_bars_and_names_no_flags():
    """rich lives in cli/ only; library messages name parameters, not the command line's flags."""
    for path in _modules():
        if _unit(path) in ("cli", "__main__"):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any(n.split(".")[0] in ("rich", "typer") for n in names), \
                    f"{path.relative_to(PACKAGE)}:{node.lineno} imports rich/typer"
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) and node.func.id.endswith("Error"):
                for arg in node.args:
                    for piece in ast.walk(arg):
                        if isinstance(piece, ast.Constant) and isinstance(piece.value, str) \
                                and FLAG.search(piece.value):
                            pytest.fail(f"{path.relative_to(PACKAGE)}:{node.lineno} names a flag in an error: "
                                        f"{piece.value!r}")


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_size(path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(PACKAGE)} has {n} lines (limit {MAX_LINES}): split it by concept"


def test_the_checker_sees_a_violation(tmp_path):
    """The import parser finds relative and absolute imports (so the tests above can fail)."""
    fake = PACKAGE / "scene.py"
    found = {u for u, _ in _imported_units(fake)}
    assert "errors" in found and "_toml" in found
    cli_app = PACKAGE / "cli" / "app.py"
    assert "errors" in {u for u, _ in _imported_units(cli_app)}
