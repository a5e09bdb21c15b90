"""numba without its JIT or without a writable cache: the simulator still runs, with a note, never a traceback.

Each case runs in a subprocess: numba reads its configuration and picks its cache directory at import.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import minefinder

PACKAGE = Path(minefinder.__file__).parent
SCENE = "[chain]\ngrains = 50\n\n[sensor]\nduration = 2.0\n"


def _run(args, env, cwd):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600, cwd=cwd,
                          env={**os.environ, **env})


def _read_only_install(tmp_path):
    """A copy of the package where numba can write no cache: a regular file stands where the package's
    ``__pycache__`` directories, NUMBA_CACHE_DIR and the user's cache directory would be created (this holds
    even for root, whom permission bits do not stop)."""
    root = tmp_path / "install"
    shutil.copytree(PACKAGE, root / "minefinder", ignore=shutil.ignore_patterns("__pycache__"))
    for folder in (root / "minefinder").rglob("*"):
        if folder.is_dir():
            (folder / "__pycache__").write_text("")
    (root / "minefinder" / "__pycache__").write_text("")
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    env = {"PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(blocker / "numba"),
           "XDG_CACHE_HOME": str(blocker / "xdg"), "HOME": str(blocker / "home"), "PYTHONDONTWRITEBYTECODE": "1"}
    return root, env


def test_no_writable_cache_falls_back_to_compiling_with_a_note(tmp_path):
    root, env = _read_only_install(tmp_path)
    code = ("import warnings\n"
            "with warnings.catch_warnings(record=True) as caught:\n"
            "    warnings.simplefilter('always')\n"
            "    from minefinder.forward import _kernels as K\n"
            "assert K.__file__.startswith(%r), K.__file__\n"
            "notes = [w for w in caught if issubclass(w.category, K.KernelCacheWarning)]\n"
            "assert len(notes) == 1 and K.CACHE_NOTE and 'NUMBA_CACHE_DIR' in K.CACHE_NOTE\n"
            "assert K.cache_is_warm() is False\n"
            "print('ok')\n" % str(root))
    out = _run(["-c", code], env, tmp_path)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


@pytest.mark.slow
def test_simulate_on_a_read_only_install_prints_one_note_line(tmp_path):
    root, env = _read_only_install(tmp_path)
    (tmp_path / "scene.toml").write_text(SCENE)
    out = _run(["-m", "minefinder", "simulate", "scene.toml", "-o", "out.csv", "-q"], env, tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Traceback" not in out.stderr
    notes = [line for line in out.stderr.splitlines() if "NUMBA_CACHE_DIR" in line]
    assert len(notes) == 1 and notes[0].startswith("note: numba finds no writable cache")
    assert (tmp_path / "out.csv").is_file()


def test_numba_disable_jit_runs_the_kernels_as_python(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    env = {"NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(PACKAGE.parent)}
    out = _run(["-m", "minefinder", "simulate", "scene.toml", "-o", "out.csv", "-q"], env, tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Traceback" not in out.stderr and "overloads" not in out.stderr
    assert len((tmp_path / "out.csv").read_text().splitlines()) == 1002     # header and 1001 samples
