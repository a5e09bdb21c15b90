"""Plotting functions return their axes; `minefinder plot` writes pictures and refuses bad input with exit 2."""

import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from minefinder import plotting
from minefinder.cli import run
from minefinder.base.errors import MinefinderError, SignalError
from minefinder.scene import paper_scene
from minefinder.io import write_signal
from minefinder.forward import pristine_twin, simulate

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def table():
    from minefinder.tables import available_default_tables, load_default_table

    if 2.5 not in available_default_tables():
        pytest.skip("no shipped Hertz table")
    return load_default_table(2.5)


@pytest.fixture(scope="module")
def record():
    """The paper's chain, five light grains at 300, vᵢ = 0.1, with a little noise; and its pristine twin."""
    res = simulate(paper_scene(depth=300, velocity=0.1))
    twin = pristine_twin(res)
    v = res.v + np.random.default_rng(1).normal(0.0, 1e-4, res.v.size)
    return res.t, v, twin.v


@pytest.fixture(scope="module")
def estimates(record, table):
    from minefinder.inversion import estimate

    t, v, pristine = record
    return estimate((t, v), 0.1, table=table), estimate((t, pristine + 0 * v), 0.1, table=table, noise=1e-3)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _is_png(path):
    return path.is_file() and path.read_bytes()[:8] == PNG


# -- plotting functions ---------------------------------------------------------------------------------

def test_plot_signal_returns_axes_on_given_and_new_axes(record, estimates):
    t, v, p = record
    ax = plotting.plot_signal(t, v)
    assert isinstance(ax, Axes)
    _, mine = plt.subplots()
    assert plotting.plot_signal(t, v, pristine=p, echo=v - p, estimate=estimates[0], truth=300, ax=mine) is mine
    assert plotting.plot_signal(t, v, echo=v - p, yscale="linear") is not None


def test_plot_echo_and_posterior(record, estimates, table):
    from minefinder.tables.model import table_model

    t, v, p = record
    found, empty = estimates
    assert found.detected and not empty.detected
    assert isinstance(plotting.plot_echo(t, v - p, estimate=found, model=table_model(table), truth=300), Axes)
    assert isinstance(plotting.plot_echo(t, v - p, estimate=empty), Axes)
    ax = plotting.plot_posterior(found, truth=300)
    assert isinstance(ax, Axes) and ax.get_xlim()[0] < found.depth < ax.get_xlim()[1]
    # nothing detected: a note instead of a curve, still axes
    ax = plotting.plot_posterior(empty)
    assert isinstance(ax, Axes) and any("no posterior" in x.get_text() for x in ax.texts)
    with pytest.raises(SignalError):
        plotting.plot_echo(t, v - p, window=(5.0, 1.0))


def test_reports_are_figures(record, estimates, table):
    from minefinder.tables.model import table_model

    t, v, p = record
    fig = plotting.signal_report(t, v, 0.1, table=table, estimate=estimates[0], truth=300)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    pm, _ = table_model(table).pristine(0.1, t)
    fig = plotting.estimate_figure(t, v, pm, estimates[0])
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    with pytest.raises(SignalError):
        plotting.estimate_figure(t, v, pm[:-1], estimates[0])
    fig = plotting.table_report(table)
    assert isinstance(fig, Figure) and len(fig.axes) == 2


def test_table_plots(table):
    ax = plotting.plot_table_laws(table)
    assert isinstance(ax, Axes) and ax.get_xscale() == "log" and ax.get_yscale() == "log"
    text = "\n".join(x.get_text() for x in ax.texts)
    assert "paper 0.250" in text and "paper 0.417" in text        # the paper's values are annotated
    assert isinstance(plotting.plot_table_laws(table, laws=("beta",), vi="reference"), Axes)
    assert isinstance(plotting.plot_table_laws(table, vi=0.05), Axes)
    ax = plotting.plot_local_slope(table)
    assert isinstance(ax, Axes) and ax.get_legend() is not None
    with pytest.raises(MinefinderError):
        plotting.plot_table_laws(table, laws=("gamma",))


def test_local_slope_without_fit_record(table):
    """Tables whose laws lack ``local_slope`` get it computed from the arrays."""
    from dataclasses import replace

    from minefinder.plotting.table import table_local_slopes

    class Stripped:
        def __getattr__(self, name):
            return getattr(table, name)

    stripped = Stripped()
    stripped.fits = {k: v for k, v in table.fits.items() if k != "local_slope"}
    stripped.laws = replace(table.laws, local_slope=None)
    rec = table_local_slopes(stripped)
    ref = table.fits["local_slope"]
    j = 0
    assert np.allclose(np.array(rec.alpha[j], dtype=float), np.array(ref["alpha"][j], dtype=float),
                       rtol=1e-9, equal_nan=True)
    assert isinstance(plotting.plot_local_slope(stripped), Axes)


def test_plot_snapshots_and_time_selection():
    t = np.arange(5) * 0.5
    v = np.random.default_rng(0).normal(size=(5, 40))
    ax = plotting.plot_snapshots(t, v, times=[0.5, 1.0], grains=(1, 30), downward=True, impurities=[(10, 14)],
                                 offset=-1.0)
    assert isinstance(ax, Axes) and len(ax.get_lines()) >= 2
    assert plotting.snapshot_times(t, [0.9, 1.1]) == [2]          # nearest snapshot, duplicates merged
    assert len(plotting.snapshot_times(t, None, count=3)) == 3
    with pytest.raises(SignalError, match="outside"):
        plotting.snapshot_times(t, [7.0])
    with pytest.raises(SignalError):
        plotting.plot_snapshots(t, v[:3])


def test_plot_loglog_fit_band():
    x = np.geomspace(10, 1000, 12)
    y = 2.0 * x**-0.4
    cov = np.array([[1e-4, 1e-5], [1e-5, 1e-5]])
    ax = plotting.plot_loglog_fit(x, y, 2.0, 0.4, cov, 10, fit_range=(20, 900))
    assert isinstance(ax, Axes) and len(ax.collections) == 1      # the confidence band


def test_save_figure_atomic(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    out = plotting.save_figure(fig, tmp_path / "a.png")
    assert _is_png(out)
    fig, _ = plt.subplots()
    with pytest.raises(MinefinderError, match="unknown format"):
        plotting.save_figure(fig, tmp_path / "a.xyz")
    fig, _ = plt.subplots()
    with pytest.raises(MinefinderError, match="does not exist") as exc:
        plotting.save_figure(fig, tmp_path / "missing" / "a.png")
    assert "missing/a.png" in str(exc.value) and ".tmp" not in str(exc.value)   # the user's name, not ours
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]   # no temporary file left behind


# -- the command line ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def signal_csv(record, tmp_path_factory):
    t, v, _ = record
    path = tmp_path_factory.mktemp("sig") / "signal.csv"
    write_signal(path, t, v)
    return path


def test_cli_plot_signal(signal_csv, tmp_path, table):
    out = tmp_path / "s.png"
    assert run(["plot", "signal", str(signal_csv), "--out", str(out)]) == 0 and _is_png(out)
    out = tmp_path / "e.png"
    assert run(["plot", "signal", str(signal_csv), "--vi", "0.1", "--estimate", "--truth", "300",
                "--out", str(out)]) == 0
    assert _is_png(out)


def test_cli_plot_table(tmp_path, table):
    from minefinder.tables import default_table_path

    out = tmp_path / "t.png"
    assert run(["plot", "table", "--exponent", "2.5", "--out", str(out)]) == 0 and _is_png(out)
    out2 = tmp_path / "t2.png"
    assert run(["plot", "table", str(default_table_path(2.5)), "--out", str(out2)]) == 0 and _is_png(out2)


def test_cli_plot_snapshots(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text("[chain]\ngrains = 120\n[[impurity]]\ndepth = 60\ncount = 5\nmass = 0.5\n"
                     "[impulse]\nvelocity = 0.05\n[sensor]\nduration = 4.0\n")
    snap = tmp_path / "snap.npz"
    assert run(["simulate", str(scene), "--out", str(tmp_path / "s.csv"), "--snapshots", str(snap),
                "--snapshot-interval", "0.5", "-q"]) == 0
    out = tmp_path / "snap.png"
    assert run(["plot", "snapshots", str(snap), "--times", "1,2,3", "--grains", "1:100", "--downward",
                "--out", str(out)]) == 0
    assert _is_png(out)
    out = tmp_path / "snap2.png"
    assert run(["plot", "snapshots", str(snap), "--out", str(out)]) == 0 and _is_png(out)


def _bad(argv, capsys, needle):
    rc = run(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, err
    assert len(err) == 1 and err[0].startswith("error:") and needle in err[0], err


def test_cli_plot_refuses_bad_input(tmp_path, capsys, signal_csv, table):
    out = str(tmp_path / "x.png")
    _bad(["plot", "signal", str(tmp_path / "nope.csv"), "--out", out], capsys, "nope.csv")
    garbage = tmp_path / "garbage.csv"
    garbage.write_text("t,v\n0,1\n1,oops\n")
    _bad(["plot", "signal", str(garbage), "--out", out], capsys, "garbage.csv")
    _bad(["plot", "signal", str(signal_csv), "--out", str(tmp_path / "x.txt1")], capsys, "unknown format")
    _bad(["plot", "signal", str(signal_csv), "--out", str(tmp_path / "no" / "x.png")], capsys, "does not exist")
    _bad(["plot", "signal", str(signal_csv), "--out", str(tmp_path)], capsys, "directory")
    _bad(["plot", "signal", str(signal_csv), "--vi", "-1", "--out", out], capsys, "--vi")
    _bad(["plot", "signal", str(signal_csv), "--vi", "5", "--estimate", "--out", out], capsys, "vi")
    _bad(["plot", "table", "--exponent", "7.25", "--out", out], capsys, "7.25")
    not_table = tmp_path / "t.npz"
    np.savez(not_table, a=np.zeros(3))
    _bad(["plot", "table", str(not_table), "--out", out], capsys, "t.npz")
    _bad(["plot", "snapshots", str(not_table), "--out", out], capsys, "no array 't'")
    snap = tmp_path / "snap.npz"
    np.savez(snap, t=np.arange(3.0), v=np.zeros((3, 10)))
    _bad(["plot", "snapshots", str(snap), "--times", "1,x", "--out", out], capsys, "--times")
    _bad(["plot", "snapshots", str(snap), "--times", "9", "--out", out], capsys, "outside")
    _bad(["plot", "snapshots", str(snap), "--grains", "5:50", "--out", out], capsys, "--grains")
    np.savez(snap, t=np.arange(3.0), v=np.zeros((4, 10)))
    _bad(["plot", "snapshots", str(snap), "--out", out], capsys, "shape")
    _bad(["plot", "snapshots", str(snap)], capsys, "--out")
    assert not (tmp_path / "x.png").exists()


def test_cli_plot_import_is_light():
    """Registering the plot commands imports neither matplotlib, numba nor scipy."""
    code = ("import sys, minefinder.cli, minefinder.cli.plot; "
            "print(sorted(m for m in ('matplotlib', 'numba', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# -- legends never cover data; axis labels carry units; a table's own fit range ----------------------------

def _legend_hits(ax, *others, drawn=False):
    """Labels of the artists (of ``ax`` and its twins) whose visible extent overlaps ``ax``'s legend.

    ``drawn``: the figure was drawn since its last change, so its layout is final and it is not drawn again (a
    large figure's draw costs seconds)."""
    from matplotlib.transforms import Bbox

    fig = ax.figure
    if not drawn:
        fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legend = ax.get_legend()
    assert legend is not None
    box = legend.get_window_extent(renderer)
    hits = []
    for axis in (ax, *others):
        area = axis.get_window_extent(renderer)
        for art in [*axis.get_lines(), *axis.collections, *axis.patches, *axis.texts]:
            if not art.get_visible():
                continue
            seen = Bbox.intersection(art.get_window_extent(renderer), area)
            if seen is not None and seen.width > 0 and seen.height > 0 and seen.overlaps(box):
                hits.append(art.get_label() or type(art).__name__)
    return hits


def _has_units(label: str) -> bool:
    return "(" in label and label.rstrip().endswith(")")


def test_snapshot_and_table_legends_cover_no_data(table):
    t = np.arange(7) * 0.5
    v = np.random.default_rng(0).normal(size=(7, 300))
    ax = plotting.plot_snapshots(t, v, impurities=[(100, 104)])
    assert _legend_hits(ax) == []
    assert _has_units(ax.get_xlabel()) and _has_units(ax.get_ylabel())
    for ax in plotting.table_report(table).axes:
        assert _legend_hits(ax) == []
        assert _has_units(ax.get_xlabel()) and _has_units(ax.get_ylabel()), (ax.get_xlabel(), ax.get_ylabel())


def fake_bench_summary():
    """A small accuracy-cost summary with every field the figure draws (no simulation)."""
    rows = []
    methods = ("verlet", "gear3", "srkn4")
    for vi in (0.05, 0.5):
        for j, m in enumerate(methods):
            for f in (0.05, 0.1, 0.2, 0.4, 0.8):
                rows.append(dict(section="forward", seconds=0.01 * (j + 1) / f, echo_error=(f ** (2 + j)) * 1e-2,
                                 velocity=vi, method=m, frontier=int(m == "srkn4"), label=f"{m} {f}",
                                 grains=1000, depth=500, dt_fraction=f))
    rows.append(dict(section="forward", seconds=0.02, echo_error=1e-6, velocity=0.05, method="auto", frontier=0,
                     label="auto (srkn4 at 0.3)", grains=1000, depth=500, dt_fraction=0.3))
    for name, xs in (("N window+cone", (1000, 3000, 10000)), ("N none", (1000, 3000, 10000)),
                     ("depth", (200, 500, 1000, 2000))):
        for x in xs:
            rows.append(dict(section="scaling", series=name, grains=x if name != "depth" else 10000,
                             depth=x if name == "depth" else 500, seconds=1e-5 * x))
    rows.append(dict(section="drift", grains=1000))
    tt = np.linspace(0, 2000, 400)
    wiggle = 3e-10 * np.sin(tt)
    series = {"gear3 dt=0.001": (tt, -1e-6 * tt), "verlet dt=0.001": (tt, 1e-4 + 0 * tt),
              "srkn4 dt=0.006": (tt, wiggle)}
    rng = np.random.default_rng(0)
    depths = np.geomspace(30, 940, 16)
    for k, name in enumerate(("reference", "srkn4 auto", "srkn4 0.8×limit", "verlet ≈ cost of auto")):
        err = np.abs(rng.normal(0.04, 0.02, depths.size)) + 1e-3
        rows.append(dict(section="downstream", calibration_seconds=48.0 / (k + 1), depth_error_median=0.03 + 0.01 * k,
                         depth_error_max=0.08 + 0.01 * k, good=k < 3, table_setting=name, case_errors=err,
                         case_depths=depths))
    orders = {(m, vi): {"order": 2.0 + j} for j, m in enumerate(methods) for vi in (0.05, 0.5)}
    return dict(rows=rows, info={"orders": orders}, series=series,
                recommendation={"method": "srkn4", "fraction": 0.3},
                downstream={"cheapest": {"table_setting": "srkn4 0.8×limit"}}, profile="test",
                machine={"cpu": "test cpu"})


def test_bench_figure_legends_cover_no_data_and_axes_are_honest():
    fig = plotting.accuracy_cost_figure(fake_bench_summary(), methods=("verlet", "gear3", "srkn4"),
                                        target_echo_error=1e-5, tolerance=0.1)
    main = [ax for ax in fig.axes if ax.get_legend() is not None]
    assert len(main) == 6
    twins = {id(a): [b for b in fig.axes if b is not a and b.bbox.bounds == a.bbox.bounds] for a in main}
    fig.canvas.draw()
    for ax in main:
        assert _legend_hits(ax, *twins[id(ax)], drawn=True) == [], ax.get_title()
        assert _has_units(ax.get_xlabel()) and _has_units(ax.get_ylabel()) or "/" in ax.get_ylabel(), \
            (ax.get_title(), ax.get_xlabel(), ax.get_ylabel())
    c = next(ax for ax in main if ax.get_title().startswith("(c)"))
    top = twins[id(c)]
    assert len(top) == 1 and "depth" in top[0].get_xlabel() and "depth" not in c.get_xlabel()
    d = next(ax for ax in main if ax.get_title().startswith("(d)"))
    assert d.get_yscale() == "log"                        # no symlog blowing round-off up into a signal
    assert any("round-off floor" in t for t in d.get_legend_handles_labels()[1])


def _with_depths_used(table, used):
    from dataclasses import replace

    class Narrow:
        def __getattr__(self, name):
            return getattr(table, name)

    narrow = Narrow()
    narrow.laws = replace(table.laws, settings=replace(table.laws.settings, depths_used=tuple(used)))
    return narrow


def test_fit_range_is_the_tables_own(table):
    from minefinder.cli.calibrate import format_summary

    narrow = _with_depths_used(table, [d for d in table.depth if 100 <= d <= 900])
    lo, hi = min(d for d in table.depth if d >= 100), max(d for d in table.depth if d <= 900)
    line = next(x for x in format_summary(narrow, "t.npz") if x.startswith("fits"))
    assert f"depths {lo:g}-{hi:g}" in line and "40-900" not in line
    ax = plotting.plot_table_laws(narrow)
    assert f"fits over depths {lo:g}–{hi:g}" in "\n".join(x.get_text() for x in ax.texts)
    ax = plotting.plot_local_slope(narrow)
    span = next(p for p in ax.patches if p.get_label() == "fitted depth range")
    xs = span.get_patch_transform().transform(span.get_path().vertices)[:, 0]
    assert (xs.min(), xs.max()) == (lo, hi)
    none = _with_depths_used(table, [])
    line = next(x for x in format_summary(none, "t.npz") if x.startswith("fits"))
    assert "none of the grid" in line


def test_cli_plot_signal_takes_vi_from_the_record(tmp_path, capsys, table):
    import json

    res = simulate(paper_scene(depth=300, velocity=0.05))
    path = write_signal(tmp_path / "s.csv", res.t, res.v)
    assert run(["plot", "signal", str(path), "--estimate", "--json", "--out", str(tmp_path / "e.png")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["vi"] == 0.05 and summary["vi_from"] == "record: -v(0)"
    assert abs(summary["estimate"]["depth"] - 300) < 1


def test_cli_messages_name_the_users_files(tmp_path, capsys, signal_csv):
    png = tmp_path / "x.png"
    fig, _ = plt.subplots()
    plotting.save_figure(fig, png)
    _bad(["estimate", str(signal_csv), "--vi", "0.1", "--table", str(png)], capsys, "not a minefinder table")
    rc = run(["estimate", str(signal_csv), "--vi", "0.1", "--plot", str(tmp_path / "nodir" / "x.png")])
    err = capsys.readouterr().err
    assert rc == 2 and "nodir/x.png" in err and ".tmp" not in err and ".out." not in err
