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


def _resolved_imports(path: Path):
    """``(line, module, names)`` of every import statement in ``path``, anywhere in it: the absolute dotted
    module and the names taken from it (none for ``import module``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _dotted(path)
    package = here if path.name == "__init__.py" else here[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = ".".join(base + (node.module.split(".") if node.module else []))
            else:
                mod = node.module or ""
            yield node.lineno, mod, tuple(a.name for a in node.names)


def _imported_units(path: Path) -> set[tuple[str, int]]:
    """``(unit, line)`` of every minefinder module that ``path`` imports (absolute or relative)."""
    out = set()
    for line, mod, names in _resolved_imports(path):
        for t in ([mod.split(".") + [n] for n in names] or [mod.split(".")]):
            if t and t[0] == "minefinder" and len(t) > 1 and t[1] in UNITS:
                out.add((t[1], line))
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


def _module_names() -> dict[str, Path]:
    return {".".join(_dotted(p)): p for p in _modules()}


def _runtime_imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """Every minefinder module that running ``path`` may import, at module level or inside a function, and
    those it names for type checkers (``if TYPE_CHECKING:``): a circle there is a circle of the design too.

    ``from P import name`` is module ``P.name`` when that is a module, else ``P``; importing a module also runs the
    ``__init__`` of each package above it, except the importer's own packages (already running).
    """
    here = _dotted(path)
    package = here if path.name == "__init__.py" else here[:-1]
    own = {".".join(package[:i]) for i in range(1, len(package) + 1)}
    found = set()
    for _, mod, names in _resolved_imports(path):
        targets = [f"{mod}.{n}" if f"{mod}.{n}" in modules else mod for n in names] or [mod]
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


_MUTATORS = {"append", "extend", "insert", "pop", "popitem", "clear", "update", "setdefault", "move_to_end", "add",
             "discard", "remove"}
_CONTAINERS = {"dict", "list", "set", "OrderedDict", "defaultdict", "deque"}


def _module_state(tree: ast.Module) -> list[str]:
    """Module-level containers the module mutates, and ``global`` rebindings: process state outside any object."""
    names = set()
    for node in tree.body:
        value, targets = None, []
        if isinstance(node, ast.Assign):
            value, targets = node.value, node.targets
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            value, targets = node.value, [node.target]
        mutable = isinstance(value, (ast.Dict, ast.List, ast.Set)) or (
            isinstance(value, ast.Call) and getattr(value.func, "id", getattr(value.func, "attr", None)) in _CONTAINERS)
        if mutable:
            names.update(t.id for t in targets if isinstance(t, ast.Name))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Global):
            found.append(f"line {node.lineno}: global {', '.join(node.names)}")
        elif isinstance(node, (ast.Assign, ast.AugAssign, ast.Delete)):
            for t in (node.targets if isinstance(node, (ast.Assign, ast.Delete)) else [node.target]):
                if isinstance(t, ast.Subscript) and isinstance(t.value, ast.Name) and t.value.id in names:
                    found.append(f"line {node.lineno}: {t.value.id}[...] changed")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in _MUTATORS \
                and isinstance(node.func.value, ast.Name) and node.func.value.id in names:
            found.append(f"line {node.lineno}: {node.func.value.id}.{node.func.attr}()")
    return found


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_process_state_outside_objects(path):
    """Caches are objects with their own lock (inversion/runcache.py) or ``functools.lru_cache``; no module keeps
    a dict or list it fills at run time, and none rebinds a global."""
    found = _module_state(ast.parse(path.read_text(encoding="utf-8")))
    assert not found, "; ".join(found)


def test_the_state_checker_sees_module_caches():
    tree = ast.parse("_C = {}\n_P = [None]\ndef f(k):\n    _C[k] = 1\n    _P[0] = 2\n"
                     "_Q = []\ndef g():\n    global X\n    _Q.append(1)\n")
    assert len(_module_state(tree)) == 4
    assert not _module_state(ast.parse("_NAMES = {'a': 1}\ndef f():\n    return _NAMES['a']\n"))

# -- private names stay in their module; private modules in their package -------------------------------------
#
# The rule: a name starting with one underscore (``_lead_time``, ``_CACHE``) is private to the module that
# defines it: no other module imports it, reads it as ``module._name`` or patches it by name. A private
# *module* (``forward/_kernels.py``, ``plotting/_style.py``) is usable only inside its own package
# (``forward/``, ``plotting/`` and below), whose modules use its public names. A package's ``__init__`` may
# import anything from its own submodules. Tests stand outside the package, except that the tests of a package
# (``tests/forward/`` for ``minefinder/forward/``) may use its private modules' public names: they test its
# internals (the kernels' coefficients and signature).

TESTS = Path(__file__).resolve().parent
#: Test files not yet held to the private-name rule.
PRIVATE_NAME_EXEMPT: set[str] = set()
#: Known uses still to be given a public name, with why they remain (file under tests/ -> names used).
PRIVATE_NAME_PENDING: dict[str, set[str]] = {}


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _dotted_name(node: ast.AST) -> list[str] | None:
    """``["a", "b", "c"]`` for the expression ``a.b.c`` (None for anything but names and attributes)."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(parts)]


def private_uses(source: str, here: str | None, modules: set[str], *, inside: str | None = None,
                 is_package: bool = False) -> dict[int, set[str]]:
    """Where ``source`` uses a private name of another minefinder module or a private module from outside it.

    Parameters
    ----------
    source : str
        Python source of the importing file.
    here : str or None
        The importer's dotted module name (``"minefinder.io.records"``; a package is its ``__init__``'s name,
        ``"minefinder.io"``); None for a file outside the package (a test).
    modules : set of str
        Dotted names of every minefinder module and package.
    inside : str or None
        The package the file counts as inside for private modules (default: ``here``'s package).
    is_package : bool
        The importer is a package's ``__init__``.

    Returns
    -------
    dict
        Line number -> the private names (``module._name``) or private modules used there.
    """
    tree = ast.parse(source)
    package = (here.split(".") if is_package else here.split(".")[:-1]) if here else []
    own = inside if inside is not None else ".".join(package)
    bad: dict[int, set[str]] = {}

    def flag(line: int, what: str):
        bad.setdefault(line, set()).add(what)

    def check_module(target: str, line: int):
        parts = target.split(".")
        for i, part in enumerate(parts):
            holder = ".".join(parts[:i])
            if _private(part) and not (own == holder or own.startswith(holder + ".")):
                flag(line, ".".join(parts[: i + 1]))
                return

    def check_name(target: str, name: str, line: int):
        if not _private(name) or target == here:
            return
        if is_package and (target == here or target.startswith(here + ".")):
            return          # a package's __init__ gathering its own submodules' names
        flag(line, f"{target}.{name}")

    aliases: dict[str, str] = {}          # local name -> the minefinder module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "minefinder":
                    check_module(a.name, node.lineno)
                    aliases[a.asname or "minefinder"] = a.name if a.asname else "minefinder"
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if not here:
                    continue
                base = package[: len(package) - (node.level - 1)]
                mod = ".".join(base + (node.module.split(".") if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "minefinder":
                continue
            check_module(mod, node.lineno)
            for a in node.names:
                full = f"{mod}.{a.name}"
                if full in modules:
                    check_module(full, node.lineno)
                    aliases[a.asname or a.name] = full
                else:
                    check_name(mod, a.name, node.lineno)

    def resolve(parts: list[str], line: int):
        """Walk ``alias.sub.name``: modules while they are modules, then the first attribute is checked."""
        target = aliases[parts[0]]
        for part in parts[1:]:
            if f"{target}.{part}" in modules:
                target = f"{target}.{part}"
                check_module(target, line)
                continue
            check_name(target, part, line)
            return

    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            parts = _dotted_name(node)
            if parts and aliases.get(parts[0]):
                resolve(parts, node.lineno)
        # setattr / getattr / delattr / monkeypatch.setattr(module, "_name", ...): a private name by string
        if isinstance(node, ast.Call) and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) \
                and isinstance(node.args[1].value, str) \
                and getattr(node.func, "attr", getattr(node.func, "id", None)) in ("setattr", "getattr", "delattr"):
            parts = _dotted_name(node.args[0])
            if parts and aliases.get(parts[0]):
                resolve([*parts, node.args[1].value], node.lineno)
    return bad


def _module_set() -> set[str]:
    return set(_module_names())


def _shown(bad: dict[int, set[str]]) -> str:
    return "\n".join(f"line {line}: {', '.join(sorted(names))}" for line, names in sorted(bad.items()))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_uses_another_modules_private_names(path):
    bad = private_uses(path.read_text(encoding="utf-8"), ".".join(_dotted(path)), _module_set(),
                       is_package=path.name == "__init__.py")
    assert not bad, f"{path.relative_to(PACKAGE)} uses private names of other modules (give them a public " \
                    f"name or move the use):\n{_shown(bad)}"


def _test_files():
    return sorted(p for p in TESTS.rglob("*.py") if "__pycache__" not in p.parts and p.name not in PRIVATE_NAME_EXEMPT)


def _package_of_test(path: Path) -> str | None:
    """``minefinder.forward`` for a file under tests/forward/ (the package whose tests it holds)."""
    rel = path.relative_to(TESTS)
    return f"minefinder.{rel.parts[0]}" if len(rel.parts) > 1 and rel.parts[0] in LAYERS else None


@pytest.mark.parametrize("path", _test_files(), ids=lambda p: str(p.relative_to(TESTS)))
def test_tests_use_public_names_only(path):
    rel = str(path.relative_to(TESTS))
    bad = private_uses(path.read_text(encoding="utf-8"), None, _module_set(), inside=_package_of_test(path))
    pending = PRIVATE_NAME_PENDING.get(rel, set())
    bad = {line: names - pending for line, names in bad.items() if names - pending}
    assert not bad, f"tests/{rel} reaches private names of minefinder:\n{_shown(bad)}"
    used = set().union(*private_uses(path.read_text(encoding="utf-8"), None, _module_set(),
                                     inside=_package_of_test(path)).values())
    assert pending <= used, f"tests/{rel} no longer uses {sorted(pending - used)}: drop it from PRIVATE_NAME_PENDING"


def test_the_private_name_checker_sees_a_violation():
    modules = {"minefinder", "minefinder.forward", "minefinder.forward._kernels", "minefinder.forward.simulate",
               "minefinder.inversion", "minefinder.inversion.simmodel", "minefinder.inversion.refine"}
    refine = "minefinder.inversion.refine"
    assert private_uses("from .simmodel import _lead_time\n", refine, modules) == {
        1: {"minefinder.inversion.simmodel._lead_time"}}
    assert private_uses("from . import simmodel as S\nS._CACHE.clear()\n", refine, modules) == {
        2: {"minefinder.inversion.simmodel._CACHE"}}
    assert private_uses("import minefinder.inversion.simmodel\nx = minefinder.inversion.simmodel._POOL\n", None,
                        modules) == {2: {"minefinder.inversion.simmodel._POOL"}}
    assert private_uses("from minefinder.inversion import simmodel\nmonkeypatch.setattr(simmodel, '_WARM', 1)\n",
                        None, modules) == {2: {"minefinder.inversion.simmodel._WARM"}}
    assert private_uses("from ..forward import _kernels\n", refine, modules) == {
        1: {"minefinder.forward._kernels"}}
    assert private_uses("from minefinder.forward._kernels import advance\n", None, modules) == {
        1: {"minefinder.forward._kernels"}}
    # allowed: a private module inside its package (and by that package's tests), a module's own private
    # names, public names, a package's __init__ gathering its submodules' names
    simulate = "minefinder.forward.simulate"
    assert private_uses("from . import _kernels as K\nK.cache_is_warm()\n", simulate, modules) == {}
    assert private_uses("from minefinder.forward import _kernels as K\nK.advance\n", None, modules,
                        inside="minefinder.forward") == {}
    assert private_uses("from minefinder.forward import _kernels as K\nK._force_change\n", None, modules,
                        inside="minefinder.forward") == {2: {"minefinder.forward._kernels._force_change"}}
    assert private_uses("def _f():\n    pass\n_f()\n", simulate, modules) == {}
    assert private_uses("from .simmodel import RecordModel\n", refine, modules) == {}
    assert private_uses("from .simmodel import _CACHE\n", "minefinder.inversion", modules, is_package=True) == {}
    # the parametrised tests above really read the package and the tests
    assert len(_modules()) > 50 and len(_test_files()) > 10
    assert _package_of_test(TESTS / "forward" / "test_x.py") == "minefinder.forward"
    assert _package_of_test(TESTS / "test_architecture.py") is None


# -- one home per concept ---------------------------------------------------------------------------------------

#: Names of concepts that have one definition (a module-level ``def``, ``class`` or assignment) in the package;
#: every other module imports it (an import, ``from … import x as y`` included, is not a definition).
CONCEPTS = (
    "MAD_TO_SIGMA", "mad_sigma", "robust_sigma", "block_noise",          # echo/noise
    "parabolic_vertex", "parabolic_peak", "lead_time",                    # base/peaks, echo/features
    "travel_time", "chain_travel_time",                                   # physics/equilibrium
    "t_quantile", "Z90", "Z90_4DP",                                       # base/stats
    "FEATURES", "ECHO_FEATURES", "POINT_FEATURES",                        # tables/checks, calibrate/runs
    "INTEGRATORS", "METHODS", "UNIT_SYSTEMS",                             # scene/schema
    "HEAD_GRAINS", "FLOOR_HEAD", "MODEL_FLOOR", "CLUTTER_FLOOR",          # inversion/headwave, scan, clutter
    "bracket", "hermite_slopes", "hermite_eval", "hermite_basis", "hermite_apply",  # tables/interp
    "BadSamples", "refuse_bad_samples", "check_samples",                  # io/checks
)
#: Names too vague to define at all (two different floors once shared the name).
VAGUE_NAMES = ("FLOOR",)
#: Numbers that are a concept's value: a literal in the one module defining it (None: derived there, a literal
#: nowhere).
CONCEPT_NUMBERS = {1.4826: "echo/noise.py", 1.6448536269514722: "base/stats.py", 1.6449: None}


def definitions(source: str) -> set[str]:
    """Names a module defines at its top level (``def``, ``class``, assignment; not imports)."""
    names = set()
    for node in ast.parse(source).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                for piece in ast.walk(target):
                    if isinstance(piece, ast.Name):
                        names.add(piece.id)
    return names


def homes(sources: dict[str, str], names) -> dict[str, list[str]]:
    """For each of ``names``, the modules (keys of ``sources``) that define it."""
    found = {name: [] for name in names}
    for module, source in sorted(sources.items()):
        for name in definitions(source) & set(names):
            found[name].append(module)
    return found


def number_homes(sources: dict[str, str], numbers) -> dict[float, list[str]]:
    """For each of ``numbers``, the modules whose code holds it as a literal."""
    found = {x: [] for x in numbers}
    for module, source in sorted(sources.items()):
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Constant) and type(node.value) is float and node.value in found \
                    and module not in found[node.value]:
                found[node.value].append(module)
    return found


def _sources() -> dict[str, str]:
    return {str(p.relative_to(PACKAGE)): p.read_text(encoding="utf-8") for p in _modules()}


def test_each_concept_has_one_home():
    found = homes(_sources(), CONCEPTS + VAGUE_NAMES)
    bad = {name: where for name, where in found.items() if len(where) != (0 if name in VAGUE_NAMES else 1)}
    assert not bad, "define each once (and import it elsewhere); define no vague name: " + \
        "; ".join(f"{n} in {w or 'no module'}" for n, w in bad.items())
    at = number_homes(_sources(), CONCEPT_NUMBERS)
    bad = {x: where for x, where in at.items() if where != ([CONCEPT_NUMBERS[x]] if CONCEPT_NUMBERS[x] else [])}
    assert not bad, "import these numbers' names instead of repeating them: " + \
        "; ".join(f"{x!r} in {w}" for x, w in bad.items())


def test_the_concept_checker_sees_a_second_home():
    sources = {"a.py": "import numpy as np\nfrom b import robust_sigma as rs\nZ90 = 1.6449\n",
               "b.py": "def robust_sigma(x):\n    return 1.4826 * x\n\nclass C:\n    def robust_sigma(self):\n"
                       "        pass\n",
               "c.py": "Z90: float = 1.64\nFLOOR, CEILING = 1e-5, 2.0\n"}
    assert homes(sources, ("robust_sigma", "Z90", "FLOOR", "np")) == {
        "robust_sigma": ["b.py"], "Z90": ["a.py", "c.py"], "FLOOR": ["c.py"], "np": []}
    assert number_homes(sources, (1.4826, 1.6449, 2.0)) == {1.4826: ["b.py"], 1.6449: ["a.py"], 2.0: ["c.py"]}

#: What plotting must never run: it draws the results it is handed.
COMPUTING = frozenset({"estimate", "simulate", "pristine_twin"})


def _computing_uses(source: str) -> list[str]:
    """``name:line`` of every call to, or import of, a :data:`COMPUTING` name in ``source`` (also as an
    attribute, ``inversion.estimate(...)``, or under another name, ``from ..inversion import estimate as e``)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
            if name in COMPUTING:
                out.append(f"{name}:{node.lineno}")
        elif isinstance(node, ast.ImportFrom):
            out += [f"{a.name}:{node.lineno}" for a in node.names if a.name in COMPUTING]
        elif isinstance(node, ast.Import):
            out += [f"{a.name}:{node.lineno}" for a in node.names if a.name.split(".")[-1] in COMPUTING]
    return out


def test_plotting_never_runs_an_estimate_or_a_simulation():
    """Plotting draws what it is handed: no module in plotting/ calls or imports estimate, simulate or
    pristine_twin (the checker itself is shown a violation of each kind)."""
    found = {str(p.relative_to(PACKAGE)): _computing_uses(p.read_text(encoding="utf-8"))
             for p in sorted((PACKAGE / "plotting").rglob("*.py"))}
    assert found and not {k: v for k, v in found.items() if v}
    bad = ("from ..inversion import estimate as run\nimport minefinder.forward.simulate\n"
           "def f(r):\n    inversion.estimate(r)\n    pristine_twin(r)\n")
    assert _computing_uses(bad) == ["estimate:1", "minefinder.forward.simulate:2", "estimate:4",
                                    "pristine_twin:5"]


def _reads_warning_words(tree: ast.AST) -> list[int]:
    """Lines where code tests the words of a warning or note (``"…" in w for w in est.warnings``)."""
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.ListComp, ast.SetComp, ast.GeneratorExp, ast.DictComp)):
            continue
        for gen in node.generators:
            source = ast.unparse(gen.iter)
            if not ("warnings" in source or "notes" in source) or not isinstance(gen.target, ast.Name):
                continue
            name = gen.target.id
            parts = list(gen.ifs) + ([node.elt] if hasattr(node, "elt") else [])
            for part in parts:
                for cmp in ast.walk(part):
                    if isinstance(cmp, ast.Compare) and any(isinstance(op, (ast.In, ast.NotIn)) for op in cmp.ops) \
                            and any(isinstance(c, ast.Name) and c.id == name for c in cmp.comparators):
                        found.append(cmp.lineno)
    return found


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_reads_a_warnings_words(path):
    """Code acts on a warning's code (``inversion.result.warning_code``), never on its words."""
    lines = _reads_warning_words(ast.parse(path.read_text(encoding="utf-8")))
    assert not lines, f"{path.relative_to(PACKAGE)} reads warning text at lines {lines}"


#: Tests that may read the words of messages that are not an estimate's and carry no code (``path``: why).
WORDS_OF_UNCODED = {
    "forward/test_simulate_numerics.py": "a simulation's regime warnings (SimulationResult.warnings)",
    "forward/test_viscoelastic.py": "a simulation's regime warnings (SimulationResult.warnings)",
    "hostile/test_readers.py": "a record reader's notes (RecordInfo.notes)",
}


@pytest.mark.parametrize("path", sorted(p for p in TESTS.rglob("test_*.py") if "__pycache__" not in p.parts),
                         ids=lambda p: str(p.relative_to(TESTS)))
def test_no_test_reads_a_warnings_words(path):
    """Tests assert on a warning's code (``est.warning_codes``, ``warning_code(w)``), never on its words."""
    if str(path.relative_to(TESTS)) in WORDS_OF_UNCODED:
        return
    lines = _reads_warning_words(ast.parse(path.read_text(encoding="utf-8")))
    assert not lines, f"tests/{path.relative_to(TESTS)} reads warning text at lines {lines}"


def test_the_warning_word_checker_sees_a_violation():
    assert _reads_warning_words(ast.parse('x = any("differs" in w for w in est.warnings)')) == [1]
    assert _reads_warning_words(ast.parse('x = [w for w in res["warnings"] if "table" not in w]')) == [1]
    assert not _reads_warning_words(ast.parse('x = [w for w in est.warnings if warning_code(w) == "a"]'))
    # the forms tests used: a count of matching warnings, a note's words, a helper's filter
    test = ('def test_x():\n    assert sum("shoulder" in w for w in est.warnings) == 2\n'
            '    assert any("3 grains" in n for n in est.notes)\n'
            'def doubts(est):\n    return [w for w in est.warnings if not any(p in w for p in NOT_DOUBT)]\n')
    assert sorted(_reads_warning_words(ast.parse(test))) == [2, 3, 5]
    assert not _reads_warning_words(ast.parse('assert "vi_replaced" in est.warning_codes'))


def _uncoded_warnings(tree: ast.AST) -> list[int]:
    """Lines where words alone (a string, an f-string, a sum of them) are added to a list of warnings: a
    warning is a ``CodedWarning(words, code)``."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "append" \
                and "warnings" in ast.unparse(node.func.value) and node.args:
            arg = node.args[0]
            words = [n for n in ast.walk(arg) if isinstance(n, ast.JoinedStr)
                     or (isinstance(n, ast.Constant) and isinstance(n.value, str))]
            if words and not (isinstance(arg, ast.Call) and ast.unparse(arg.func).endswith("CodedWarning")):
                found.append(node.lineno)
    return found


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_every_warning_is_created_with_a_code(path):
    if _unit(path) == "forward":         # a simulation's regime warnings are not an estimate's
        return
    lines = _uncoded_warnings(ast.parse(path.read_text(encoding="utf-8")))
    assert not lines, f"{path.relative_to(PACKAGE)} adds a warning without a code at lines {lines}"


def test_the_uncoded_warning_checker_sees_a_violation():
    bad = ('warnings.append(f"the fit at {d} failed")\nhead_warnings.append("plain " + words)\n'
           'ctx.warnings.append(("no bottom " "data"))\n')
    assert _uncoded_warnings(ast.parse(bad)) == [1, 2, 3]
    good = ('warnings.append(CodedWarning(f"the fit at {d} failed", "fit_singular"))\nwarnings.append(reason)\n'
            'notes.append("words")\n')
    assert not _uncoded_warnings(ast.parse(good))


def test_every_package_folder_is_installed():
    """pyproject.toml lists every subpackage (a folder missing there is absent from an installed minefinder)."""
    import tomllib

    listed = set(tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {".".join(_dotted(p.parent / "__init__.py")) for p in PACKAGE.rglob("__init__.py")
               if "__pycache__" not in p.parts}
    assert folders - listed == set(), f"add to [tool.setuptools] packages: {sorted(folders - listed)}"
