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

#: Layer of each subpackage of ``minefinder`` (a module's layer is its folder's; higher layers may import lower ones).
LAYERS = {
    "base": 0, "physics": 1, "scene": 2, "forward": 3, "echo": 4, "io": 4, "tables": 5, "calibrate": 6,
    "inversion": 7, "plotting": 8, "bench": 9, "survey": 9, "pod": 9, "cli": 10,
}
#: The only modules allowed flat at ``minefinder/``: the package, its entry point and the re-export shims of old
#: import paths (each with the layer of what it re-exports).
FLAT = {"__init__": 0, "__main__": 10, "errors": 0, "simulate": 3, "signal_io": 4, "records": 4}
UNITS = {**LAYERS, **FLAT}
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
            if t and t[0] == "minefinder" and len(t) > 1 and t[1] in UNITS:
                out.add((t[1], node.lineno))
    return out


def test_every_module_has_a_layer():
    missing = sorted({_unit(p) for p in _modules()} - set(UNITS))
    assert not missing, f"give these modules a layer in tests/test_architecture.py and the README: {missing}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    unit = _unit(path)
    layer = UNITS[unit]
    bad = []
    for target, line in sorted(_imported_units(path)):
        if target == unit:
            continue
        if (target == "cli" and unit != "__main__") or UNITS[target] > layer:
            bad.append(f"line {line}: {unit} ({LAYER_NAMES[layer]}) imports {target} "
                       f"({LAYER_NAMES[UNITS[target]]})")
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
    fake = PACKAGE / "scene" / "schema.py"
    found = {u for u, _ in _imported_units(fake)}
    assert "base" in found
    cli_app = PACKAGE / "cli" / "app.py"
    assert "base" in {u for u, _ in _imported_units(cli_app)}


def test_no_flat_modules_but_the_package_entry_and_shims():
    flat = sorted(p.stem for p in PACKAGE.glob("*.py"))
    extra = sorted(set(flat) - set(FLAT))
    assert not extra, f"move these flat modules into their layer's folder: {extra}"


def _type_checking_lines(tree: ast.AST) -> set[int]:
    """Line numbers inside ``if TYPE_CHECKING:`` blocks (imports there never run)."""
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", None)) == "TYPE_CHECKING":
            for child in node.body:
                lines.update(range(child.lineno, child.end_lineno + 1))
    return lines


def _module_names() -> dict[str, Path]:
    return {".".join(_dotted(p)): p for p in _modules()}


def _runtime_imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """Every minefinder module that running ``path`` may import, at module level or inside a function.

    ``from P import name`` is module ``P.name`` when that is a module, else ``P``; importing a module also runs the
    ``__init__`` of each package above it, except the importer's own packages (already running).
    """
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_lines(tree)
    here = _dotted(path)
    package = here if path.name == "__init__.py" else here[:-1]
    found = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = ".".join(base + (node.module.split(".") if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names]
        own = {".".join(package[:i]) for i in range(1, len(package) + 1)}
        for target in targets:
            if not target.startswith("minefinder"):
                continue
            parts = target.split(".")
            for i in range(1, len(parts) + 1):
                name = ".".join(parts[:i])
                if name in modules and name not in own and name != ".".join(here):
                    found.add(name)
    return found


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter[0]
                    counter[0] += 1
                    stack.append(child)
                    on.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                    break
                if child in on:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        out.append(sorted(component))
    return out


def _import_graph() -> dict[str, set[str]]:
    modules = _module_names()
    return {name: _runtime_imports(path, modules) for name, path in modules.items()}


def test_no_import_circle_at_runtime():
    """No module imports itself back through others, counting imports inside functions."""
    circles = _circles(_import_graph())
    assert not circles, "import circles: " + "; ".join(" <-> ".join(c) for c in circles)


def test_the_circle_finder_finds_a_circle():
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _circles({"a": {"b"}, "b": set()}) == []
    graph = _import_graph()
    assert "minefinder.base.errors" in graph["minefinder.scene.schema"]
