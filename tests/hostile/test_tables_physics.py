"""Hostile calibration tables: the shipped table altered into physical nonsense, saved with ``save_table``, is
refused when loaded, naming what contradicts the chain it claims to describe (not only what breaks shapes)."""

import copy
import dataclasses

import numpy as np
import pytest

from minefinder.base.errors import TableError
from minefinder.tables import load_default_table
from minefinder.tables.format import load_table, save_table


@pytest.fixture(scope="module")
def shipped():
    return load_default_table(2.5)


def _load_altered(tmp_path, table, meta=None, **arrays):
    """Save the shipped table with ``meta`` and ``arrays`` replaced (no content checks on the way), load it."""
    fake = dataclasses.replace(table, meta=meta if meta is not None else table.meta, **arrays)
    path = save_table(fake, tmp_path / "altered.npz")
    return load_table(path)


def test_the_shipped_tables_pass():
    for n in (2.5, 3.0, 3.5, 4.0):
        load_default_table(n)


def test_a_metadata_exponent_that_disagrees_with_the_chain_and_fits_is_refused(shipped, tmp_path):
    meta = copy.deepcopy(shipped.meta)
    meta["exponent"] = 3.0
    with pytest.raises(TableError, match="metadata exponent 3 disagrees with its base scene's chain.exponent 2.5"):
        _load_altered(tmp_path, shipped, meta)


def test_a_metadata_exponent_that_disagrees_with_the_calibration_spec_is_refused(shipped, tmp_path):
    meta = copy.deepcopy(shipped.meta)
    meta["spec"] = meta["spec"].replace("[calibration]\nexponent = 2.5", "[calibration]\nexponent = 4.0")
    with pytest.raises(TableError, match="disagrees with its calibration spec's exponent 4"):
        _load_altered(tmp_path, shipped, meta)


def test_all_zero_templates_are_refused(shipped, tmp_path):
    with pytest.raises(TableError, match="templates are all zeros"):
        _load_altered(tmp_path, shipped, template=np.zeros_like(shipped.template))


def test_echo_times_decreasing_with_depth_are_refused(shipped, tmp_path):
    with pytest.raises(TableError, match="'onset_time'.*echo times must increase with depth"):
        _load_altered(tmp_path, shipped, onset_time=shipped.onset_time[:, ::-1, :].copy(),
                      peak_time=shipped.peak_time[:, ::-1, :].copy())
    with pytest.raises(TableError, match="'peak_time'.*echo times must increase with depth"):
        _load_altered(tmp_path, shipped, peak_time=shipped.peak_time[:, ::-1, :].copy())


def test_pulse_arrivals_decreasing_with_depth_are_refused(shipped, tmp_path):
    lp = shipped.leading_peak_time.copy()
    lp[:, :500] = lp[:, :500][:, ::-1]
    with pytest.raises(TableError, match="arrival times must increase with depth"):
        _load_altered(tmp_path, shipped, leading_peak_time=lp)


def test_an_echo_after_the_bottom_echo_is_refused(shipped, tmp_path):
    onset = shipped.onset_time.copy()
    onset[:, -1, :] = shipped.wall_echo_time[:, None] + 1.0
    with pytest.raises(TableError, match="after the bottom's echo"):
        _load_altered(tmp_path, shipped, onset_time=onset)


def test_a_zero_echo_amplitude_is_refused(shipped, tmp_path):
    pv = shipped.peak_velocity.copy()
    pv[0, 3, 2] = 0.0
    with pytest.raises(TableError, match="'peak_velocity' is 0"):
        _load_altered(tmp_path, shipped, peak_velocity=pv)
