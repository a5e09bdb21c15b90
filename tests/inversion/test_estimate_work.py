"""Work an estimate does not repeat: one load of a shipped table per process, one feature grid per (table, vᵢ)
for the first guesses, and BLAS kept to one thread while the simulations use the cores."""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.inversion import sequential
from minefinder.inversion.known_medium import load_estimate_table
from minefinder.inversion.runcache import single_threaded_blas
from minefinder.tables import load_default_table, resolve_table, shipped_table, table_model, tables_equal


def test_a_shipped_table_is_loaded_once_and_shared():
    """An estimate resolved the shipped table five times per process, each a fresh load (and model) of ~0.1 s."""
    first = load_estimate_table(None, 2.5)
    assert load_estimate_table(None, 2.5) is first and resolve_table(None, None) is first
    assert resolve_table() is shipped_table(2.5) is first
    assert shipped_table(3) is shipped_table(3.0) is resolve_table(None, 3)
    fresh = load_default_table(2.5)                  # the explicit loader still reads a copy of its own
    assert fresh is not first and tables_equal(fresh, first)
    assert table_model(first) is table_model(load_estimate_table(None, 2.5))


def test_table_guess_evaluates_the_feature_grid_once_per_model_and_vi(monkeypatch):
    model = table_model(shipped_table(2.5))
    calls = []
    real = type(model).features

    def counted(self, *args, **kwargs):
        calls.append(args[0])
        return real(self, *args, **kwargs)

    T, A = model.features(0.0537, 400.0, 0.5)
    monkeypatch.setattr(type(model), "features", counted)
    d1, m1 = sequential.table_guess(model, 0.0537, float(T), float(A))
    d2, m2 = sequential.table_guess(model, 0.0537, float(T) + 0.01, float(A))
    assert len(calls) == 1
    assert d1 == pytest.approx(400.0, abs=1.0) and m1 == pytest.approx(0.5, rel=0.05)
    sequential.table_guess(model, 0.0611, float(T), float(A))      # another vᵢ: its own grid
    assert calls == [0.0537, 0.0611]
    # the same guess as the grid computed afresh
    d = np.linspace(model.depth[0], model.depth[-1], 1200)
    m = np.exp(np.linspace(model.log_m[0], model.log_m[-1], 41))
    Tm, Am = real(model, 0.0537, d[:, None], m[None, :])
    cost = ((float(T) + 0.01 - Tm) / 0.01) ** 2 + ((float(A) - Am) / (0.1 * abs(float(A)) + 1e-30)) ** 2
    i, j = np.unravel_index(np.argmin(cost), cost.shape)
    assert (d2, m2) == (float(d[i]), float(m[j]))


def _blas_threads():
    from threadpoolctl import threadpool_info

    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_single_threaded_blas_holds_within_the_block_only():
    before = _blas_threads()
    with single_threaded_blas():
        assert all(n == 1 for n in _blas_threads())
    assert _blas_threads() == before


def test_the_estimate_runs_with_one_blas_thread(monkeypatch):
    import importlib

    E = importlib.import_module("minefinder.inversion.estimate")     # the module, not the function it exports
    seen = []

    class Stop(Exception):
        pass

    def spy(*args, **kwargs):
        seen.append(_blas_threads())
        raise Stop

    monkeypatch.setattr(E, "estimate_known", spy)
    t = np.arange(100) * 0.01
    with pytest.raises(Stop):
        E.estimate((t, np.where(t == 0, -0.05, 0.0)), 0.05)
    assert seen and all(n == 1 for n in seen[0])
    # the fitted medium's estimate (the command line's default) too, from its head-wave fit on
    M = importlib.import_module("minefinder.inversion.medium_estimate")
    monkeypatch.setattr(M, "fit_medium", spy)
    with pytest.raises(Stop):
        E.estimate((t, np.where(t == 0, -0.05, 0.0)), 0.05, medium="fit")
    assert len(seen) == 2 and all(n == 1 for n in seen[1])


def test_models_of_other_grain_counts_share_the_run_without_objects():
    """The count search refits one echo with eight grain counts; each re-simulated the same object-free chain."""
    from minefinder.inversion.runcache import RunCache
    from minefinder.inversion.simmodel import RecordModel
    from minefinder.scene import paper_scene

    t = np.arange(0.0, 4.0, 0.01)
    cache = RunCache()
    five = RecordModel(paper_scene(depth=None, grains=60), 0.1, t, count=5, dt=0.005, cache=cache)
    y = five.fine_signal([], 60, 3.0)
    three = five.with_count(3)
    assert np.array_equal(three.fine_signal([], 60, 3.0), y) and three.n_sims == 0
    # with an object the count matters: its own run
    a, b = five.fine_signal([(20, 0.5)], 60, 3.0), three.fine_signal([(20, 0.5)], 60, 3.0)
    assert three.n_sims == 1 and not np.array_equal(a, b)
