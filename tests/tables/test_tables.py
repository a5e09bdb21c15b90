"""Tests of minefinder.tables: the table contract, save/load, errors, the shipped defaults and `table show`."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from minefinder.cli import run
from minefinder.base.errors import TableError
from minefinder.scene import Chain, Scene
from minefinder.tables.laws import LocalSlopes, PerViLaws, PowerLawFit, RPoint, TableLaws
from minefinder.tables import (SCHEMA_VERSION, Table, available_default_tables, default_table_path, load_default_table,
                               load_table, make_table, resolve_table, save_table, tables_equal)

FEATURE_NAMES = ("onset_time", "peak_time", "peak_velocity", "max_abs", "backscatter_ratio")


@pytest.fixture(scope="module")
def small_table(tmp_path_factory) -> Table:
    """A real (tiny) calibration of a 200-grain chain: 2 vᵢ × 4 depths × 2 masses."""
    from minefinder.calibrate import CalibrationSpec, calibrate

    spec = CalibrationSpec(base_scene=Scene(chain=Chain(grains=200)), vi=(0.02, 0.1), depths=(20, 45, 90, 150),
                           mass_ratios=(0.5, 2.0))
    return calibrate(spec, tmp_path_factory.mktemp("t") / "small.npz", backend="serial", progress=False)


@pytest.fixture(scope="module")
def hertz() -> Table:
    return load_default_table(2.5)


# -- contract -------------------------------------------------------------------------------------------------
def test_contract_shapes_and_attributes(small_table):
    t = small_table
    V, D, M = t.shape
    assert (V, D, M) == (2, 4, 2)
    assert t.meta["schema_version"] == SCHEMA_VERSION and t.exponent == 2.5 and t.count == 5
    assert isinstance(t.base_scene, Scene) and t.base_scene.chain.grains == 200 and not t.base_scene.impurities
    assert t.depth.dtype.kind == "i" and np.all(np.diff(t.vi) > 0) and np.all(np.diff(t.mass_ratio) > 0)
    P = t.pristine_v.shape[1]
    assert t.pristine_v.shape == (V, P) and t.pristine_v.dtype == np.float64
    np.testing.assert_array_equal(t.pristine_t, np.arange(P) * t.sample_interval)
    assert np.all(t.pristine_t[-1] >= t.wall_echo_time + 3.0)
    assert t.leading_peak.shape == (V, 200) and np.all(t.leading_peak[:, :150] > 0)
    for name in FEATURE_NAMES:
        a = getattr(t, name)
        assert a.shape == (V, D, M) and a.dtype == np.float64 and np.all(np.isfinite(a)), name
    L = t.template.shape[-1]
    assert t.template.shape == (V, D, M, L) and t.template.dtype == np.float32
    assert t.template_dt == 0.01 and t.template_pre == 0.2 and t.template_time()[0] == pytest.approx(-0.2)
    for key in ("alpha", "alpha_ci", "beta", "beta_ci", "alpha_plus_beta", "alpha_plus_beta_ci", "R", "local_slope"):
        assert key in t.fits
    assert [r["vi"] for r in t.fits["R"]] == list(t.vi)
    for key in ("minefinder_version", "base_scene", "exponent", "grids", "solver", "sample_interval", "created"):
        assert key in t.meta
    with pytest.raises(ValueError):     # arrays are read-only
        t.peak_time[0, 0, 0] = 1.0


def test_polarity_and_timing(small_table):
    t = small_table
    light, heavy = 0, 1
    assert np.all(t.peak_velocity[:, :, light] < 0) and np.all(t.peak_velocity[:, :, heavy] > 0)
    assert np.all(t.backscatter_ratio[:, :, light] < 0) and np.all(t.backscatter_ratio[:, :, heavy] > 0)
    assert np.all(np.diff(t.peak_time, axis=1) > 0)            # deeper: later
    assert np.all(t.peak_time > t.onset_time)
    assert np.all(t.peak_time < t.wall_echo_time[:, None, None])
    # the template starts `template_pre` before the onset, where the echo has not risen yet
    pre = int(round(t.template_pre / t.template_dt))
    assert np.all(np.abs(t.template[..., :pre - 2]) < 0.1 * t.max_abs[..., None])
    i_peak = np.rint((t.peak_time - t.onset_time + t.template_pre) / t.template_dt).astype(int)
    at_peak = np.take_along_axis(t.template, i_peak[..., None], axis=-1)[..., 0]
    np.testing.assert_allclose(at_peak, t.peak_velocity, rtol=0.05)


def test_table_model_reproduces_grid_points(small_table):
    """The one interpolant (minefinder.tables.model) is exact on the grid and monotone in depth between it."""
    from minefinder.base.errors import EstimateError
    from minefinder.tables.model import TableModel

    t = small_table
    model = TableModel(t)
    for i, vi in enumerate(t.vi):
        for k, m in enumerate(t.mass_ratio):
            d = t.depth.astype(float)
            T, A = model.features(float(vi), d, np.full_like(d, m))
            np.testing.assert_allclose(T, t.peak_time[i, :, k], rtol=1e-10)
            np.testing.assert_allclose(A, t.peak_velocity[i, :, k], rtol=1e-10)
    m0 = float(t.mass_ratio[0])
    mid = model.features(0.05, 60.0, m0)[0]
    assert model.features(0.05, 45.0, m0)[0] < mid < model.features(0.05, 90.0, m0)[0]
    with pytest.raises(EstimateError):
        model.check_vi(0.5)


# -- save / load ----------------------------------------------------------------------------------------------
def test_round_trip_is_exact(small_table, tmp_path):
    path = save_table(small_table, tmp_path / "t.npz")
    back = load_table(path)
    assert tables_equal(small_table, back)
    assert back.meta == small_table.meta and back.fits == small_table.fits
    assert not list(tmp_path.glob(".*tmp*"))          # atomic write left no temporary file
    with np.load(path, allow_pickle=False) as z:       # plain arrays and JSON strings, no pickles
        assert all(z[k].dtype != object for k in z.files)
        json.loads(str(z["meta"][()]))


def test_tables_equal_notices_differences(small_table):
    arrays = dict(small_table.arrays())
    arrays["peak_time"] = arrays["peak_time"] + 1e-12
    other = make_table(small_table.meta, small_table.fits, arrays)
    assert not tables_equal(small_table, other)
    assert tables_equal(small_table, make_table(dict(small_table.meta, created="x"), small_table.fits,
                                                small_table.arrays()))


def _write_npz(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def test_load_errors_are_table_errors(small_table, tmp_path):
    good = save_table(small_table, tmp_path / "good.npz")
    raw = good.read_bytes()
    cases = {
        "missing": tmp_path / "nope.npz",
        "text": tmp_path / "text.npz",
        "truncated": tmp_path / "trunc.npz",
        "flipped": tmp_path / "flipped.npz",
        "npy": tmp_path / "plain.npy",
        "foreign_npz": _write_npz(tmp_path / "foreign.npz", x=np.arange(3)),
        "pickled": _write_npz(tmp_path / "pickled.npz", meta=np.array([{"a": 1}], dtype=object)),
        "not_json": _write_npz(tmp_path / "notjson.npz", meta=np.array("{not json")),
        "other_format": _write_npz(tmp_path / "other.npz", meta=np.array(json.dumps({"format": "x"}))),
        "directory": tmp_path,
    }
    cases["text"].write_text("hello, I am not a table\n")
    cases["truncated"].write_bytes(raw[: len(raw) // 2])
    flipped = bytearray(raw)
    flipped[len(raw) // 3: len(raw) // 3 + 64] = bytes(64)
    cases["flipped"].write_bytes(bytes(flipped))
    np.save(cases["npy"], np.arange(4))
    for name, path in cases.items():
        with pytest.raises(TableError) as info:
            load_table(path)
        msg = str(info.value)
        assert "\n" not in msg and msg, name


def test_unknown_schema_and_incomplete_table(small_table, tmp_path):
    with np.load(save_table(small_table, tmp_path / "g.npz"), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"][()]))
    meta["schema_version"] = 99
    _write_npz(tmp_path / "v99.npz", **{**arrays, "meta": np.array(json.dumps(meta))})
    with pytest.raises(TableError, match="schema version 99"):
        load_table(tmp_path / "v99.npz")
    partial = {k: v for k, v in arrays.items() if k != "template"}
    _write_npz(tmp_path / "partial.npz", **partial)
    with pytest.raises(TableError, match="template"):
        load_table(tmp_path / "partial.npz")
    bad_shape = dict(arrays, peak_time=arrays["peak_time"][:1])
    _write_npz(tmp_path / "shape.npz", **bad_shape)
    with pytest.raises(TableError, match="shape"):
        load_table(tmp_path / "shape.npz")


def test_save_to_unwritable_place_is_table_error(small_table, tmp_path):
    with pytest.raises(TableError):
        save_table(small_table, tmp_path / "no" / "such" / "dir" / "t.npz")


# -- shipped defaults -----------------------------------------------------------------------------------------
def test_shipped_tables_exist_and_load_without_numba(tmp_path):
    """Loading a shipped table reads arrays only: no numba, no simulator kernels (its time, about 10 ms, is
    reported by benchmarks/bench_estimate.py, not asserted here)."""
    assert set(available_default_tables()) == {2.5, 3.0, 3.5, 4.0}
    assert default_table_path(3) == default_table_path(3.0)
    code = ("import sys; from minefinder.tables import load_default_table as f; t = f(2.5); "
            "print(t.vi.size > 0, 'numba' in sys.modules, 'minefinder.forward._kernels' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    loaded, numba_loaded, kernels_loaded = out.stdout.split()
    assert (loaded, numba_loaded, kernels_loaded) == ("True", "False", "False")
    total = sum(p.stat().st_size for p in available_default_tables().values())
    assert total < 6e6            # "a few MB in all"


def test_unknown_exponent_lists_available():
    with pytest.raises(TableError, match=r"available: 2\.5, 3, 3\.5, 4"):
        default_table_path(5.0)


def test_shipped_tables_are_complete():
    for n, path in available_default_tables().items():
        t = load_table(path)
        assert t.exponent == n and t.base_scene.chain.grains == 1000 and t.count == 5
        assert t.vi[0] <= 0.005 and t.vi[-1] >= 0.2
        assert t.depth[0] <= 20 and t.depth[-1] >= 950
        assert t.mass_ratio[0] <= 0.25 and t.mass_ratio[-1] >= 4 and np.any((t.mass_ratio > 1) & (t.mass_ratio < 2))
        assert t.meta["missing_echoes"] == 0
        for name in FEATURE_NAMES:
            assert np.all(np.isfinite(getattr(t, name))), (n, name)


def test_shipped_hertz_table_reproduces_the_paper(hertz):
    f = hertz.fits
    assert f["alpha"] == pytest.approx(0.250, abs=0.01)
    assert f["beta"] == pytest.approx(0.167, abs=0.035)
    assert f["alpha_plus_beta"] == pytest.approx(0.417, abs=0.03)
    R = {r["vi"]: r["R"] for r in f["R"]}
    assert abs(R[0.1] / R[0.01] - 1) < 0.10
    assert f["settings"]["mass_ratio"] == 0.5 and f["settings"]["reference_vi"] == 0.1


def test_shipped_other_exponents():
    t3 = load_default_table(3)
    assert t3.fits["alpha_plus_beta"] == pytest.approx(0.378, abs=0.03)
    R = {r["vi"]: r["R"] for r in t3.fits["R"]}
    assert abs(R[0.1] / R[0.01] - 1) < 0.10
    # α measured on every grain by the simulator tests (vᵢ = 0.1): close to each other for n >= 3, all below Hertz's 0.25
    measured = {3.0: 0.214, 3.5: 0.203, 4.0: 0.201}
    for n, alpha in measured.items():
        assert load_default_table(n).fits["alpha"] == pytest.approx(alpha, abs=0.005), n
        assert load_default_table(n).fits["alpha"] < load_default_table(2.5).fits["alpha"] - 0.02


def test_local_slopes_drift_with_depth(hertz):
    ls = hertz.fits["local_slope"]
    iv = ls["vi"].index(0.1)
    d = np.array(ls["depth"])
    s = np.array(ls["alpha_plus_beta"][iv])
    shallow, deep = s[(d > 40) & (d < 80)].mean(), s[(d > 500) & (d < 900)].mean()
    assert deep - shallow > 0.1      # the returned peak's power law is only approximate


# -- typed laws -----------------------------------------------------------------------------------------------
def test_laws_round_trip_every_table(small_table):
    for t in [small_table, *(load_table(p) for p in available_default_tables().values())]:
        laws = t.laws
        assert t.laws is laws and isinstance(laws, TableLaws) and laws.fitted and laws.error is None
        assert TableLaws.from_dict(t.fits).to_dict() == t.fits
        f = t.fits
        assert laws.alpha == f["alpha"] and laws.alpha_ci == tuple(f["alpha_ci"])
        assert laws.alpha_plus_beta == f["alpha_plus_beta"] == laws.alpha_plus_beta_fit.exponent
        assert laws.settings.depth_min == f["settings"]["depth_min"] and laws.settings.method == f["settings"]["method"]
        assert all(isinstance(r, RPoint) for r in laws.R) and [r.vi for r in laws.R] == list(t.vi)
        assert all(isinstance(p, PerViLaws) for p in laws.per_vi) and len(laws.per_vi) == t.vi.size
        fit = laws.per_vi[0].alpha_fit
        assert isinstance(fit, PowerLawFit) and fit.rms_residual == f["per_vi"][0]["alpha_fit"]["rms_residual"]
        assert isinstance(laws.local_slope, LocalSlopes)
        assert laws.local_slope.alpha.shape == (t.vi.size, t.depth.size - 1)


def test_laws_of_a_table_without_fits(small_table):
    for fits in ({}, {"error": "a common-exponent fit needs at least one point per row and two in all"}):
        laws = TableLaws.from_dict(fits)
        assert not laws.fitted and laws.alpha is None and laws.R == () and laws.to_dict() == fits
    t = make_table(small_table.meta, {"error": "too few depths"}, small_table.arrays())
    assert t.laws.error == "too few depths"
    from minefinder.cli.calibrate import format_summary

    assert format_summary(t, "x.npz")[-1] == "fits        none: too few depths"


def _broken(fits, path, value):
    import copy

    out = copy.deepcopy(fits)
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


@pytest.mark.parametrize("path, value, match", [
    (("settings",), KeyError, "missing key 'settings'"),
    (("alpha",), "0.25", "alpha must be a number"),
    (("alpha",), True, "alpha must be a number"),
    (("alpha_ci",), [0.2], "alpha_ci must be a list of two numbers"),
    (("R", 0, "ci"), None, r"R\[0\]\.ci must be a list"),
    (("R", 0, "extra"), 1, r"R\[0\]: unknown key 'extra'"),
    (("per_vi", 1, "beta_fit", "cov", 0), "x", r"per_vi\[1\]\.beta_fit\.cov\[0\] must be a list"),
    (("per_vi", 1, "beta_fit", "dof"), 1.5, "dof must be an integer"),
    (("local_slope", "alpha"), [[0.1, 0.2], [0.3]], "local_slope.alpha must be a rectangular array"),
    (("settings", "method"), 3, "settings.method must be a string"),
    (("per_vi",), {}, "per_vi must be a list"),
])
def test_malformed_laws_are_one_line_table_errors(hertz, path, value, match):
    with pytest.raises(TableError, match=match) as info:
        TableLaws.from_dict(_broken(hertz.fits, path, value))
    assert "\n" not in str(info.value) and str(info.value).startswith("table fits: ")
    t = make_table(hertz.meta, _broken(hertz.fits, path, value), hertz.arrays())      # loads; .laws refuses
    with pytest.raises(TableError, match=match):
        t.laws


def test_resolve_table(hertz):
    assert resolve_table(hertz) is hertz and resolve_table(hertz, 2.5) is hertz
    assert resolve_table().exponent == 2.5 and resolve_table(None, None).exponent == 2.5
    assert resolve_table(None, 3).exponent == 3.0
    path = default_table_path(3.5)
    for given in (path, str(path), bytes(path)):
        assert resolve_table(given, None).exponent == 3.5
    with pytest.raises(TableError, match="for exponent 2.5, not 3") as info:
        resolve_table(hertz, 3)
    assert info.value.parameter == "exponent"
    with pytest.raises(TableError, match="for exponent 3.5, not 2.5"):
        resolve_table(path, 2.5)
    with pytest.raises(TableError, match="must be a Table, a path or None") as info:
        resolve_table(42)
    assert info.value.parameter == "table"
    with pytest.raises(TableError, match="available"):
        resolve_table(None, 7)


# -- `minefinder table show` ----------------------------------------------------------------------------------
def test_table_show_json_default(capsys):
    assert run(["table", "show", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("exponent", "alpha", "alpha_ci", "beta", "beta_ci", "alpha_plus_beta", "alpha_plus_beta_ci", "R",
                "grids", "metadata"):
        assert key in out
    assert out["exponent"] == 2.5 and len(out["alpha_ci"]) == 2
    assert set(out["R"][0]) >= {"vi", "R", "ci"}
    assert out["grids"]["depth"]["min"] <= 20 and out["grids"]["vi"]["max"] >= 0.2


def test_table_show_text_and_file(capsys, small_table, tmp_path):
    path = save_table(small_table, tmp_path / "s.npz")
    assert run(["table", "show", str(path)]) == 0
    text = capsys.readouterr().out
    assert "alpha+beta" in text and "R(vi)" in text and "N = 200" in text
    assert run(["table", "show", "--exponent", "3.5"]) == 0
    assert "n = 3.5" in capsys.readouterr().out


@pytest.mark.parametrize("args", [["table", "show", "--exponent", "7"], ["table", "show", "missing.npz"]])
def test_table_show_errors(capsys, args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err


@pytest.mark.slow
@pytest.mark.parametrize("exponent", [2.5, 3.0])
def test_shipped_table_is_reproducible(exponent, tmp_path):
    """Rebuilding a shipped table from its spec with this simulator gives it back bit for bit (~15-25 s each).

    Fails after a change of the simulator or of the feature code: rebuild with
    ``python calibration/rebuild.py`` and review the fits in calibration/README.md.
    """
    from minefinder.calibrate import CalibrationSpec, calibrate
    from minefinder.tables import shipped_table_dir

    spec_path = shipped_table_dir() / f"paper-n{exponent:g}.toml"
    fresh = calibrate(CalibrationSpec.from_toml(spec_path), tmp_path / "t.npz", n_jobs=2, progress=False)
    assert tables_equal(fresh, load_default_table(exponent))
