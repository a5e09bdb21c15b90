"""Layered ground in the simulator: the interface is itself an echo, and objects below it arrive at the layered
travel time (:func:`minefinder.physics.equilibrium.travel_time` with each contact's stiffness and each grain's mass)."""

import pytest

from minefinder.echo import echo_features
from minefinder.forward import ChainModel, simulate
from minefinder.scene import Impurity, Layer, paper_scene

L, D = 150, 300                   # the interface (first grain of the layer) and an object below it
BASE = paper_scene(depth=None, velocity=0.05).with_(chain={"grains": 400})
LAYERED = BASE.with_(layers=[Layer(start=L, mass=2.0, contact_coefficient=0.5 * 5657.0)])


def test_the_interface_echoes_at_the_round_trip_time_to_it():
    tt = ChainModel.from_scene(LAYERED).travel_time()
    duration = 2.5 * tt[L - 1]
    res = simulate(LAYERED.with_(sensor={"duration": duration}))
    echo = res.v - simulate(BASE.with_(sensor={"duration": duration})).v
    f = echo_features(res.t, echo)
    # measured 5.138 against 5.216: the dispersed front runs a little ahead of the linear sound speed
    assert f.onset_time == pytest.approx(2 * tt[L - 1], rel=0.03)
    assert f.polarity == 1                     # heavier, softer ground below: the top grain is pushed up first


def test_objects_below_the_interface_arrive_at_the_layered_travel_time():
    layered_tt = ChainModel.from_scene(LAYERED).travel_time()
    uniform_tt = ChainModel.from_scene(BASE).travel_time()
    sc = LAYERED.with_(impurities=[Impurity(depth=D, count=5, mass=0.5)],
                       sensor={"duration": 2.4 * layered_tt[D - 1]})
    res = simulate(sc)
    f = echo_features(res.t, res.v - simulate(sc.pristine()).v)
    assert f.onset_time == pytest.approx(2 * layered_tt[D - 1], rel=0.03)      # measured 12.15 against 12.25
    assert f.onset_time > 1.2 * 2 * uniform_tt[D - 1]                           # not the uniform chain's 9.34
    assert f.polarity == -1                                                      # a light object
