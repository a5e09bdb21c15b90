"""``minefinder calibrate`` and ``minefinder table show``.

Heavy modules (the simulator, numba, joblib, dask) are imported inside the commands so ``--help`` stays instant.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err, gib
from .options import GRID_HELP, Backend
from .progress import sweep_bar

table_app = typer.Typer(help="Inspect calibration tables.", no_args_is_help=True, rich_markup_mode=None)


def build_spec(spec: Path | None = None, *, scene: Path | None = None, exponent: float | None = None,
               vi: str | None = None, depths: str | None = None, impurity_mass: str | None = None,
               impurity_count: int | None = None):
    """The calibration spec of the command line: the spec file (or defaults), then the flags on top."""
    from ..calibrate import CalibrationSpec

    overrides = dict(scene=scene, exponent=exponent, vi=vi, depths=depths, impurity_mass=impurity_mass,
                     count=impurity_count)
    if spec is not None:
        return CalibrationSpec.from_toml(spec, **overrides)
    return CalibrationSpec.from_dict({}, **overrides)


def calibrate_command(
    out: Annotated[str, typer.Option("--out", "-o", metavar="<path>", help="Table file to write (.npz).",
                                     show_default=False)],
    spec: Annotated[Optional[Path], typer.Option("--spec", help="Calibration spec (TOML).")] = None,
    scene: Annotated[Optional[Path], typer.Option("--scene", help="Base scene (TOML): the medium.")] = None,
    exponent: Annotated[Optional[float], typer.Option("--exponent", help="Contact exponent n.")] = None,
    vi: Annotated[Optional[str], typer.Option("--vi", help="Impulses (program units): a list 0.01,0.05,0.1; "
                                              "a:b:s (a to b inclusive in steps of s); or a:b:Ng (N values "
                                              "spaced geometrically, e.g. 0.005:0.2:6g).")] = None,
    depths: Annotated[Optional[str], typer.Option("--depths", help="Depths (grain index of the shallowest "
                                                  "impurity grain): " + GRID_HELP)] = None,
    impurity_mass: Annotated[Optional[str], typer.Option("--impurity-mass", help="Impurity mass(es), e.g. 0.5 "
                                                         "or 0.25,0.5,2.")] = None,
    impurity_count: Annotated[Optional[int], typer.Option("--impurity-count", help="Impurity grains.")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Finish an interrupted run from <out>.parts/.")] = False,
    n_jobs: Annotated[int, typer.Option("--n-jobs", "-j", help="Workers (-1: all cores).")] = -1,
    backend: Annotated[Backend, typer.Option("--backend", help="Where the runs execute (dask: with "
                                             "--scheduler, or a local cluster).")] = Backend.loky,
    scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="dask scheduler address "
                                                     "(tcp://host:8786); default: a local cluster.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the table summary as JSON.")] = False,
    max_memory: Annotated[Optional[float], typer.Option(help="Memory limit of one run in GiB (checked for the "
                                                        "longest run before any work).  [default: 8, or a third "
                                                        "of the RAM if less]", show_default=False)] = None,
):
    """Sweep the simulator over (vi, depth, impurity mass) and write a calibration table.

    Grids (--vi, --depths, --impurity-mass) are a list a,b,c; a:b:s, from a to b inclusive in steps of s
    (50:900:50 is 50, 100, ..., 900); or a:b:Ng, N values spaced geometrically from a to b (20:950:24g:
    24 depths from 20 to 950, rounded to whole grains).
    """
    from ..calibrate import calibrate
    from ..calibrate.sweep import effective_jobs, validate_backend

    from ..base.atomic import check_outputs, terminate_as_interrupt
    from ..calibrate.build import check_table_output

    backend = backend.value
    validate_backend(backend, n_jobs, scheduler)      # before any work
    check_outputs({"out": out}, {"spec": spec, "scene": scene, "spec's scene": _spec_scene(spec)})
    check_table_output(out)
    the_spec = build_spec(spec, scene=scene, exponent=exponent, vi=vi, depths=depths, impurity_mass=impurity_mass,
                          impurity_count=impurity_count)
    jobs = effective_jobs(n_jobs, backend, scheduler) if backend != "serial" else 1
    if backend != "serial" and n_jobs != -1 and jobs < n_jobs:     # said even with --quiet: never silently
        err(f"note: --n-jobs {n_jobs} is more than the {jobs} usable cores of this machine: running {jobs} "
            "workers (--backend dask --scheduler ADDRESS runs more on a cluster)")
    if not quiet:
        v, d, m = the_spec.grid_shape
        err(f"calibrating n = {the_spec.exponent:g}: {v} vi x {d} depths x {m} masses = {the_spec.n_runs} runs "
            f"({backend}, n_jobs = {jobs})")
    with terminate_as_interrupt(), sweep_bar(not quiet) as progress:     # SIGTERM keeps what finished, as ^C
        table = calibrate(the_spec, out, resume=resume, backend=backend, n_jobs=n_jobs, scheduler=scheduler,
                          progress=progress, max_memory=gib(max_memory))
    build = table.meta.get("build", {})
    if not quiet:
        err(f"wrote {out} ({build.get('runs_this_session', 0)} runs this session, {build.get('seconds', 0):.1f} s)")
    if as_json:
        emit_json(table.summary())
    else:
        print("\n".join(format_summary(table, out)))


def _spec_scene(spec: Path | None):
    """The scene file a spec names (``[calibration] scene = "..."``), if any (for the same-file check)."""
    if spec is None:
        return None
    from ..base.toml import read_toml_file
    from ..base.errors import CalibrationError

    cal = read_toml_file(spec, "spec", CalibrationError).get("calibration")
    name = cal.get("scene") if isinstance(cal, dict) else None
    return (Path(spec).parent / name) if isinstance(name, str) else None


@table_app.command("show")
def show_command(
    table: Annotated[Optional[Path], typer.Argument(help="Table file; default: the shipped table of the "
                                                    "paper's medium.", show_default=False)] = None,
    exponent: Annotated[float, typer.Option("--exponent", "-n", help="Exponent of the shipped table.")] = 2.5,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON on stdout.")] = False,
):
    """Show a calibration table's fitted laws, grids and metadata."""
    from ..tables.format import default_table_path, load_table

    path = table if table is not None else default_table_path(exponent)
    tab = load_table(path)
    if as_json:
        summary = tab.summary()
        summary["path"] = str(path)
        emit_json(summary)
    else:
        print("\n".join(format_summary(tab, path)))


def _ci(ci) -> str:
    if ci is None or not all(math.isfinite(c) for c in ci):
        return "[n/a]"
    return f"[{ci[0]:.4f}, {ci[1]:.4f}]"


def _val(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.4f}"


def _fit_range(s) -> str:
    """The depths the fits used (the grid inside the fit window), e.g. ``100-900 (17 grid depths)``."""
    used = s.depths_used
    if not used:
        return f"none of the grid inside the fit window {s.depth_min:g}-{s.depth_max:g}"
    return f"{min(used):g}-{max(used):g} ({len(used)} grid depths)"


def format_summary(tab, path) -> list[str]:
    """Readable lines describing a table (``table show`` and the end of ``calibrate``)."""
    m, laws, ch = tab.meta, tab.laws, tab.base_scene.chain
    lines = [
        f"table       {path}",
        f"            schema {m.get('schema_version')}, minefinder {m.get('minefinder_version')}, "
        f"created {m.get('created')}",
        f"medium      N = {ch.grains}, n = {ch.exponent:g}, a = {ch.contact_coefficient:g}, grain mass "
        f"{ch.mass:g}, g = {ch.gravity:g}, bottom {ch.bottom}; impurity of {tab.count} grains",
        f"grids       vi {tab.vi[0]:g}..{tab.vi[-1]:g} ({tab.vi.size}), depth {tab.depth[0]}..{tab.depth[-1]} "
        f"({tab.depth.size}), mass ratio {', '.join(f'{x:g}' for x in tab.mass_ratio)}",
        f"solver      {tab.method}, dt = {tab.dt:.6g}, sample interval {tab.sample_interval:g}, "
        f"{int(m.get('missing_echoes', 0))} grid points without an echo",
    ]
    s = laws.settings
    if s is None:
        lines.append(f"fits        none: {laws.error}" if laws.error else "fits        none")
        return lines
    level = f"{100 * s.confidence:g} % CI"
    lines += [
        f"fits        least squares in log-log, depths {_fit_range(s)}, mass ratio {s.mass_ratio:g}, {level}",
        f"  alpha       {_val(laws.alpha)}  {_ci(laws.alpha_ci)}   v(d)/vi = A d^-alpha, vi = {s.reference_vi:g}",
        f"  beta        {_val(laws.beta)}  {_ci(laws.beta_ci)}   v_b/v = B d^-beta, vi = {s.reference_vi:g}",
        f"  alpha+beta  {_val(laws.alpha_plus_beta)}  {_ci(laws.alpha_plus_beta_ci)}   "
        "v_r/vi = R(vi) d^-(alpha+beta), one exponent for all vi",
        f"  R(vi)       vi          R        {level}",
    ]
    for r in laws.R:
        lines.append(f"              {r.vi:<10.4g}  {_val(r.R)}   {_ci(r.ci)}")
    return lines
