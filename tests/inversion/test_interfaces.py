"""Layered ground in the inversion: an interface is fitted by simulation, chosen against an object by evidence,
reported in ``interfaces`` (never as an object), and objects below it are read with the layer's travel time."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.codes import WARNING_CODES
from minefinder.inversion.interface import InterfaceFit, fit_interface, layered_model, widened_below
from minefinder.inversion.multiecho import shipped_tables
from minefinder.inversion.result import Estimate, InterfaceEstimate
from minefinder.inversion.runcache import RunCache
from minefinder.inversion.simmodel import RecordModel
from minefinder.scene import Impurity, Layer, paper_scene

VI = 0.05
BASE = paper_scene(depth=None, velocity=VI)
A = BASE.chain.contact_coefficient


def _layered(start, mass, stiffness, objects=()):
    sc = BASE.with_(impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects])
    return replace(sc, layers=(Layer(start=start, mass=mass, contact_coefficient=A * stiffness),))


def _model(t, cache=None):
    tab = shipped_tables()[2.5]
    return RecordModel(tab.base_scene, VI, t, count=int(tab.count), contact_ratios=tab.impurity_contact_ratios,
                       cache=cache)


def test_models_differing_only_in_their_layers_do_not_share_simulations():
    t = np.arange(0.0, 6.0, 0.002)
    rm = _model(t, cache=RunCache())
    plain = rm.signal([], 200)
    layered = layered_model(rm, Layer(start=60, mass=2.0, contact_coefficient=0.5 * A)).signal([], 200)
    # the layer's echo (round trip to grain 60 ≈ 4.4) is in the record: a shared cache entry would hide it
    assert np.max(np.abs(layered - plain)) > 0.05 * VI


def test_an_object_mass_below_an_interface_is_a_ratio_to_the_layers_grains():
    t = np.arange(0.0, 6.0, 0.002)
    lm = layered_model(_model(t, cache=RunCache()), Layer(start=60, mass=1.5, contact_coefficient=A))
    assert lm.host_mass(30) == 1.0 and lm.host_mass(100) == 1.5
    # a ratio of 1 below the interface is a grain of the layer: no object, the pristine layered record
    np.testing.assert_allclose(lm.signal([(100, 1.0)], 200), lm.signal([], 200), atol=1e-12)


@pytest.mark.parametrize("start, mass, stiffness", [(60, 1.5, 0.7), (80, 0.7, 2.0)])
def test_an_interface_is_fitted_within_a_grain_from_a_few_grains_off(start, mass, stiffness):
    sc = _layered(start, mass, stiffness).with_(chain={"grains": 300}, sensor={"duration": 10.0})
    r = simulate(sc)
    rm = _model(r.t, cache=RunCache())
    pristine = rm.signal([], 300)
    T = r.t[np.argmax(np.abs(r.v - pristine) > 1e-3 * VI)]
    sel = (r.t >= T - 0.6) & (r.t <= T + 2.5)
    w = np.full(r.t.size, 1.0 / (1e-3 * VI) ** 2)
    fi = fit_interface(rm, r.v, w, start - 3, 300, sel)
    rep = fi.report()
    assert abs(rep["depth"] - start) <= 1.0
    assert rep["depth_interval"][0] <= start <= rep["depth_interval"][1]
    assert rep["mass_ratio"] == pytest.approx(mass, rel=0.02)
    assert rep["stiffness_ratio"] == pytest.approx(stiffness, rel=0.02)
    assert rep["kind"] == "interface"


def test_depths_below_an_interface_carry_the_layers_travel_time_uncertainty():
    fi = InterfaceFit(start=400, depth=400.0, depth_sigma=0.1, log_ratios=np.log([1.5, 0.7]),
                      cov=np.diag([0.01 ** 2, 0.02 ** 2]), chi2=1.0, n=100, profile={})
    echoes = [dict(depth=300.0, depth_sigma=0.01, depth_interval=(299.98, 300.02)),
              dict(depth=700.0, depth_sigma=0.01, depth_interval=(699.98, 700.02))]
    above, below = widened_below(echoes, fi)
    assert above["depth_interval"] == (299.98, 300.02)
    # 300 grains counted at a speed known to ½·(0.01 ⊕ 0.02), each with the 0.003 floor: ±5.6 grains at 90 %
    rel = 0.5 * math.hypot(math.hypot(0.01, 0.003), math.hypot(0.02, 0.003))
    assert below["depth_sigma"] == pytest.approx(math.hypot(0.01, 300 * rel), rel=1e-6)
    assert below["depth_interval"][0] < 698.5 and below["depth_interval"][1] > 701.5


def test_interfaces_are_in_the_estimates_json_and_text_and_read_back():
    iface = InterfaceEstimate(depth=400.0, depth_interval=(399.0, 401.0), mass_ratio=1.5,
                              mass_ratio_interval=(1.49, 1.51), stiffness_ratio=0.7, stiffness_ratio_interval=(0.69, 0.71))
    est = Estimate(detected=False, depth=None, depth_interval=None, depth_m=None, depth_m_interval=None,
                   arrival_time=None, arrival_time_sigma=None, peak_velocity=None, peak_velocity_sigma=None,
                   polarity=None, reflector=None, mass_ratio=None, mass_ratio_interval=None, snr=0.0, noise_sigma=1e-6,
                   detection_statistic=0.0, detection_threshold=5.0, false_alarm=1e-3, depth_powerlaw=None, vi=VI,
                   exponent=2.5, converged=True, interfaces=(iface,))
    d = json.loads(json.dumps(est.to_dict()))
    assert d["interfaces"] == [{"depth": 400.0, "depth_interval": [399.0, 401.0], "mass_ratio": 1.5,
                                "mass_ratio_interval": [1.49, 1.51], "stiffness_ratio": 0.7,
                                "stiffness_ratio_interval": [0.69, 0.71], "kind": "interface"}]
    assert Estimate.from_dict(d).interfaces == (iface,)
    assert "interface at grain 400.00 [399.00, 401.00]" in est.summary()
    assert WARNING_CODES["interface_suspected"].severity == "warning"


def _check_interface(est, start):
    assert len(est.interfaces) == 1
    i = est.interfaces[0]
    assert abs(i.depth - start) <= 2.0
    assert i.depth_interval[0] <= start <= i.depth_interval[1]
    return i


@pytest.mark.slow
@pytest.mark.parametrize("start, mass, stiffness", [(300, 0.7, 0.5), (700, 2.0, 2.0), (500, 0.7, 2.0),
                                                    (450, 2.0, 0.5)])
def test_a_layer_without_an_object_is_one_interface_and_no_object(start, mass, stiffness):
    r = simulate(_layered(start, mass, stiffness))
    est = estimate((r.t, r.v), None)
    i = _check_interface(est, start)
    assert not est.echoes and not est.detected
    assert i.mass_ratio_interval[0] <= mass <= i.mass_ratio_interval[1]
    assert i.stiffness_ratio_interval[0] <= stiffness <= i.stiffness_ratio_interval[1]


@pytest.mark.slow
@pytest.mark.parametrize("start, mass, stiffness, depth, object_mass, vi", [
    (400, 1.5, 0.7, 700, 2.0, VI),
    (415, 0.7215, 1.72, 520, 0.5, 0.0746),       # the stiffer, lighter layer of the effects bench's first record
])
def test_an_object_below_an_interface_is_found_with_the_layers_travel_time(start, mass, stiffness, depth,
                                                                            object_mass, vi):
    sc = _layered(start, mass, stiffness, objects=[(depth, object_mass)]).with_(impulse={"velocity": vi})
    r = simulate(sc)
    est = estimate((r.t, r.v), None)
    _check_interface(est, start)
    objects = [e for e in est.echoes if e.depth > start]      # (a stiff layer's record may hold step phantoms above)
    assert len(objects) == 1
    e = objects[0]
    assert abs(e.depth - depth) <= 1.0 and e.depth_interval[0] <= depth <= e.depth_interval[1]
    assert e.mass_ratio == pytest.approx(object_mass / mass, rel=0.05)       # a ratio to the layer's grains


@pytest.mark.slow
def test_uniform_records_have_no_interface():
    pristine = simulate(BASE)
    assert estimate((pristine.t, pristine.v), None).interfaces == ()
    r = simulate(BASE.with_(impurities=[Impurity(depth=300, count=5, mass=2.0)]))
    est = estimate((r.t, r.v), None)
    assert est.interfaces == () and len(est.echoes) == 1 and abs(est.echoes[0].depth - 300) <= 1.0
