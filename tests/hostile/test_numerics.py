"""Numerics (c4, all ``-m slow``: they compile and run reference simulations): exit 0 only if the answer is right
-- a damped chain gains no energy, the automatic step agrees with a fine reference run, a tiny impulse
responds linearly -- or with a warning on stderr, else a one-line refusal."""

from __future__ import annotations

import json
import math
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar, run_cli, strict_constant
from tests.hostile.inputs import PRISTINE, scene_case, scene_with, sim, write

CASES: list[Case] = []
case = registrar(CASES)


# numerics: exit 0 only if the answer is right (or with a warning on stderr), else exit 2
def _read_csv_out(path):
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=2, ndmin=2)
    return data[:, 0], data[:, 1]


def _damping_case(gamma, expect="error_or_ok"):
    """A damped chain cannot gain energy: the kinetic energy of all grains (snapshots) stays below the impulse's
    ½·m₁·vᵢ². The impurity grains (mass 0.5) make γ·dt/m large at the automatic step."""
    def check(d, r):
        with np.load(d / "snap.npz") as z:
            v = z["v"]
        ke = 0.5 * np.sum(v ** 2, axis=1)          # grain mass 1, impurity 0.5: an upper bound
        ratio = float(ke.max() / (0.5 * 0.1 ** 2))
        assert ratio <= 1.001, f"damping {gamma}: kinetic energy reaches {ratio:.3g} × the impulse energy"
    text = scene_with(chain=f"damping = {gamma}", impurity="depth = 80\ncount = 5\nmass = 0.5")
    return scene_case(text, lambda: sim("hostile.toml", "out.csv", "--snapshots", "snap.npz",
                                         "--snapshot-interval", "0.1"),
                       expect=expect, check_ok=check, allow=("out.csv", "snap.npz"))


for _g in (150, 175, 200):
    case("c4", f"numerics-damping-{_g}", _damping_case(_g))


def _reference_case(text_fn, ref_factor=16, tol=1e-4, vi=None, expect="error_or_ok"):
    """Run a scene with the automatic step (--json gives dt), then with dt = the sample interval / k
    (k >= ref_factor·si/dt_auto); the signals must agree to tol·vi, or the run must warn or refuse."""
    def setup(d, a, fx):
        write(d, "hostile.toml", text_fn(solver=""))

        def check(dd, r):
            if re.search(r"warn", r.stderr, re.I):
                return
            summary = json.loads(r.stdout, parse_constant=strict_constant)
            dt_auto, si = summary["dt"], summary["sample_interval"]
            k = max(1, math.ceil(ref_factor * si / dt_auto))
            with tempfile.TemporaryDirectory() as ref:
                Path(ref, "ref.toml").write_text(text_fn(solver=f'[solver]\nmethod = "srkn4"\ndt = {si / k!r}\n'))
                rr = run_cli(sim("ref.toml", "ref.csv"), ref, timeout=60)
                assert rr.rc == 0, rr.describe()
                _, v_ref = _read_csv_out(Path(ref, "ref.csv"))
            _, v = _read_csv_out(dd / "out.csv")
            n = min(v.size, v_ref.size)
            vi_ = vi if vi is not None else abs(v[0])
            err = np.max(np.abs(v[:n] - v_ref[:n])) / vi_
            assert err <= tol, f"automatic step {dt_auto:g}: signal error {err:.3g}·vi > {tol:g}·vi, no warning"
        return Call(sim("hostile.toml", "out.csv", "--json"), expect=expect, check_ok=check,
                    allow=("out.csv",), timeout=60)
    return setup


def _pristine_text(grains, chain, vi, duration, si=0.002):
    def fn(solver):
        return PRISTINE.format(grains=grains, chain_extra=chain, vi=vi, si=si, duration=duration, solver=solver)
    return fn


case("c4", "numerics-auto-step-gravity0-top-load-1e-12",
     _reference_case(_pristine_text(50, "gravity = 0.0\ntop_load = 1e-12", 0.1, "10.0")))
case("c4", "numerics-auto-step-one-grain", _reference_case(_pristine_text(1, "", 0.1, "5.0")))
case("c4", "numerics-auto-step-n2-vi10", _reference_case(_pristine_text(100, "exponent = 2.0", 10.0, "3.0")))


def _tiny_vi_case(vi):
    """v/vi of a vi = 1e-8 impulse and of a tiny impulse must agree to 1e-3 (linear regime), or refuse."""
    def setup(d, a, fx):
        write(d, "hostile.toml", _pristine_text(100, "", vi, "4.0")(solver=""))

        def check(dd, r):
            with tempfile.TemporaryDirectory() as ref:
                Path(ref, "ref.toml").write_text(_pristine_text(100, "", 1e-8, "4.0")(solver=""))
                rr = run_cli(sim("ref.toml", "ref.csv"), ref, timeout=60)
                assert rr.rc == 0, rr.describe()
                _, v_ref = _read_csv_out(Path(ref, "ref.csv"))
            _, v = _read_csv_out(dd / "out.csv")
            n = min(v.size, v_ref.size)
            err = np.max(np.abs(v[:n] / vi - v_ref[:n] / 1e-8))
            assert err <= 1e-3, f"vi = {vi:g}: v/vi differs from the linear response by {err:.3g}"
        return Call(sim("hostile.toml", "out.csv"), expect="error_or_ok", check_ok=check, allow=("out.csv",),
                    timeout=60)
    return setup


# controls: ordinary scenes must pass the same checks (they validate the checks, not the code)
case("c4", "numerics-auto-step-control-paper-chain", _reference_case(_pristine_text(200, "", 0.1, "6.0"), expect="ok"))
case("c4", "numerics-damping-control-1", _damping_case(1, expect="ok"))
for _vi in (1e-15, 1e-20):
    case("c4", f"numerics-tiny-vi-{_vi:g}", _tiny_vi_case(_vi))


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
