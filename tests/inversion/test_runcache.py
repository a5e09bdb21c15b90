"""The run cache the record models share: thread-safe, bounded, and handed to a model explicitly."""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

from minefinder.inversion.runcache import RUN_CACHE, RunCache, map_pairwise
from minefinder.inversion.simmodel import RecordModel
from minefinder.scene import paper_scene


def test_get_put_and_the_byte_budget():
    cache = RunCache(max_bytes=3 * 8 * 10)
    for k in range(5):
        cache.put(k, np.full(10, float(k)))
    assert len(cache) == 3 and cache.nbytes == 240
    assert cache.get(0, 10) is None and cache.get(1, 10) is None       # the oldest were dropped
    assert np.array_equal(cache.get(4, 5), np.full(5, 4.0))
    assert cache.get(4, 11) is None                                     # shorter than asked: a miss
    cache.clear()
    assert len(cache) == 0 and cache.nbytes == 0


def test_concurrent_puts_keep_the_byte_count_exact():
    """Without the lock, racing pops and puts lose or double-count bytes (and OrderedDict raises)."""
    cache = RunCache(max_bytes=50 * 800)
    errors = []

    def work(seed):
        rng = np.random.default_rng(seed)
        try:
            for _ in range(3000):
                k = int(rng.integers(0, 200))
                cache.put(k, np.zeros(100))
                cache.get(int(rng.integers(0, 200)), 50)
        except Exception as exc:            # noqa: BLE001 - any failure of the structure counts
            errors.append(exc)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)             # switch threads often, so an unlocked cache races within the run
    try:
        threads = [threading.Thread(target=work, args=(s,)) for s in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert not errors
    assert cache.nbytes == 800 * len(cache) <= 50 * 800


def test_a_model_uses_the_cache_it_is_given():
    t = np.arange(0.0, 4.0, 0.01)
    own = RunCache()
    model = RecordModel(paper_scene(depth=None, grains=60), 0.1, t, count=1, dt=0.005, cache=own)
    y = model.fine_signal([], 60, 3.0)
    assert len(own) == 1 and model.with_count(2).cache is own
    assert own is not RUN_CACHE
    again = RecordModel(paper_scene(depth=None, grains=60), 0.1, t, count=1, dt=0.005, cache=own)
    assert np.array_equal(again.fine_signal([], 60, 3.0), y) and again.n_sims == 0      # served by the cache


def test_sensors_share_runs_unless_their_instruments_differ():
    """The model sets the sensor's grains, grid and duration itself: sensors differing only there share a run (the
    run is the one each would simulate); a different instrument is a different run."""
    t = np.arange(0.0, 4.0, 0.01)
    base = paper_scene(depth=None, grains=60)
    own = RunCache()

    def model(cache=own, **sensor):
        return RecordModel(base.with_(sensor=sensor), 0.1, t, count=1, dt=0.005, cache=cache)

    y = model().fine_signal([], 60, 3.0)
    listing = {"grains": list(range(1, 61)), "sample_interval": 0.01, "duration": 7.0}
    wide = model(**listing)
    assert np.array_equal(wide.fine_signal([], 60, 3.0), y) and wide.n_sims == 0 and len(own) == 1
    assert np.array_equal(model(cache=RunCache(), **listing).fine_signal([], 60, 3.0), y)   # what it would simulate
    for instrument in ({"gain": 2.0}, {"delay": 0.25}, {"quantity": "displacement"},
                       {"response": {"kind": "butterworth", "order": 2, "cutoff": 5.0}}):
        other = model(**instrument)
        assert not np.array_equal(other.fine_signal([], 60, 3.0), y) and other.n_sims == 1, instrument
    assert len(own) == 5


def test_map_pairwise_keeps_order():
    assert map_pairwise(lambda x: x * x, range(7)) == [x * x for x in range(7)]
    assert map_pairwise(lambda x: -x, range(3), threads=1) == [0, -1, -2]


def test_limited_threads_keeps_a_thread_to_its_own_simulations_and_only_that_thread():
    from minefinder.base.errors import EstimateError
    from minefinder.inversion import runcache

    def where(_):
        return threading.current_thread().name

    unlimited = runcache.simulation_threads()
    with runcache.limited_threads(1):
        assert runcache.simulation_threads() == 1
        assert set(map_pairwise(where, range(4))) == {threading.current_thread().name}
        seen = []
        other = threading.Thread(target=lambda: seen.append(runcache.simulation_threads()))
        other.start()
        other.join()
        assert seen == [unlimited]                    # another thread keeps its own limit
        with runcache.limited_threads(None):
            assert runcache.simulation_threads() == unlimited
        assert runcache.simulation_threads() == 1
    assert runcache.simulation_threads() == unlimited
    if unlimited >= 2:                                # two cores: the shared worker takes every other item
        assert len(set(map_pairwise(where, range(4)))) == 2
    for bad in (0, -1, 1.5, True):
        with pytest.raises(EstimateError, match="threads must be"):
            with runcache.limited_threads(bad):
                pass
