"""A scene that names neither the viscoelastic law nor a layer runs as it did before they existed.

The numbers were recorded by the simulator before ``chain.damping_law`` and ``[[layer]]`` were added (the traces
were also compared bit for bit then); here they are compared to 1e-10, far below any change of scheme (a
first-order damping split moves them by ~1e-4) yet above another CPU's rounding.
"""

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.scene import paper_scene

#: scene -> (dt, Σ|traces|, Σ traces², sample index, traces[index, 0], traces[-1, -1]) of the earlier code
RECORDED = {
    "paper": (0.006384193329311873, 6.204538575156718, 0.15618070333084771, 7340, -0.011481395305958484,
              1.2011078585247715e-05),
    "damped": (0.006951702987648074, 1.9979032877943068, 0.034078995832979186, 667, 0.00013921239968766886,
               4.9143817660095034e-05),
    "gear_damped": (0.001, 1.2913302302655123, 0.03354718259098312, 333, 0.0003122644566754347,
                    8.546524775420456e-05),
}


def _scene(name):
    if name == "paper":
        return paper_scene()
    if name == "damped":
        return paper_scene(depth=300, velocity=0.05).with_(chain={"grains": 400, "damping": 5.0},
                                                           sensor={"duration": 4.0, "grains": [1, 100]})
    return paper_scene(depth=100, velocity=0.05).with_(chain={"grains": 200, "damping": 2.0},
                                                       solver={"method": "gear3", "dt": 1e-3}, sensor={"duration": 2.0})


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_scenes_without_the_new_effects_are_unchanged(name):
    dt, total, square, i, at_i, last = RECORDED[name]
    r = simulate(_scene(name))
    assert r.dt == pytest.approx(dt, rel=1e-13)
    got = (float(np.abs(r.traces).sum()), float((r.traces**2).sum()), float(r.traces[i, 0]), float(r.traces[-1, -1]))
    np.testing.assert_allclose(got, (total, square, at_i, last), rtol=1e-10)
    assert r.scene.layers == () and r.scene.chain.damping_law == "dashpot"
