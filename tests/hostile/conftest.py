"""Session fixtures of the hostile-input tests: the shared inputs, built once by the command line itself."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.hostile.harness import SRC, run_cli, run_inproc
from tests.hostile.inputs import SCENE, SPEC, Assets, bomb_table


@pytest.fixture(scope="session")
def assets(tmp_path_factory) -> Assets:
    root = tmp_path_factory.mktemp("assets")
    (root / "scene.toml").write_text(SCENE)
    (root / "spec.toml").write_text(SPEC)
    r = run_inproc(["simulate", "scene.toml", "-o", "sig.csv", "--snapshots", "snap.npz", "-q"], root)
    assert r.rc == 0, r.describe()
    r = run_inproc(["calibrate", "--spec", "spec.toml", "--out", "table.npz", "--backend", "serial", "-q"], root)
    assert r.rc == 0, r.describe()
    # The children's numba cache (their own NUMBA_CACHE_DIR) is filled once here, with time to compile, so no
    # case's short timeout is spent compiling.
    r = run_cli(["simulate", "scene.toml", "-o", "warm.csv", "-q"], root, timeout=600)
    assert r.rc == 0, r.describe()
    n3 = Path(SRC) / "calibration" / "paper-n3.npz"
    if not n3.is_file():   # installed layout
        n3 = Path(SRC) / "minefinder" / "calibration" / "paper-n3.npz"
    return Assets(root, root / "scene.toml", root / "sig.csv", root / "table.npz", root / "snap.npz", n3)


@pytest.fixture(scope="session")
def signal_arrays(assets):
    """(t, v) of the shared signal, read with numpy (not minefinder)."""
    data = np.loadtxt(assets.sig, delimiter=",", comments="#", skiprows=2)
    return data[:, 0], data[:, 1]


@pytest.fixture(scope="session")
def bombs(assets, tmp_path_factory):
    root = tmp_path_factory.mktemp("bombs")
    with np.load(assets.table) as z:
        V, D, M, _ = z["template"].shape
    return {
        # 1.4 GB of float32 templates (V, D, M, L) in a ~6 MB file; the metadata says L = 160
        "template": bomb_table(assets.table, root / "template_bomb.npz", "template", (V, D, M, 45_000_000)),
        # 1.2 GB pristine signals (V, P); the metadata says P ~ 5000
        "pristine_v": bomb_table(assets.table, root / "pristine_bomb.npz", "pristine_v", (V, 150_000_000)),
    }

