"""The inputs of the hostile-input cases: a small scene, spec and table (built once per session by the CLI
itself, see ``conftest.py``), copies of them with one thing changed, and the command lines the cases run."""

from __future__ import annotations

import json
import os
import shutil
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from tests.hostile.harness import DEFAULT_TIMEOUT, Call

HUGE_INT = 10 ** 400           # an integer above 1e308
SPARSE_SIZE = 2 << 30          # oversized (sparse) input files
BIG_TEXT = 5_000_000           # a 5 MB value inside a TOML file

SCENE = """\
[chain]
grains = 200

[[impurity]]
depth = 80
count = 5
mass = 0.5

[impulse]
velocity = 0.1

[sensor]
grains = [1]
sample_interval = 0.002
duration = "auto"
"""

PRISTINE = """\
[chain]
grains = {grains}
{chain_extra}
[impulse]
velocity = {vi!r}

[sensor]
grains = [1]
sample_interval = {si!r}
duration = {duration}
{solver}
"""

SPEC = """\
[calibration]
vi = [0.05, 0.1]
depths = [20, 40, 80, 120]

[scene.chain]
grains = 200
"""

TINY_SPEC = """\
[calibration]
vi = [0.1]
depths = [20, 40]

[scene.chain]
grains = 100
"""


@dataclass
class Assets:
    root: Path
    scene: Path
    sig: Path
    table: Path
    snap: Path
    n3_table: Path

    def copy(self, name, dst: Path, as_name=None) -> Path:
        target = dst / (as_name or getattr(self, name).name)
        shutil.copyfile(getattr(self, name), target)
        return target


def write_signal_csv(path: Path, t, v, units="program"):
    with open(path, "w") as fh:
        if units:
            fh.write(f"# units: {units}\n")
        fh.write("t,v\n")
        for a, b in zip(t, v):
            fh.write(f"{float(a)!r},{float(b)!r}\n")


def table_with(src: Path, dst: Path, *, meta=None, fits=None, arrays=None, raw_meta=None, raw_fits=None):
    """Copy a table, changing its metadata (a function of the dict), fits or arrays (name -> function)."""
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    m = json.loads(str(data["meta"][()]))
    if meta is not None:
        m = meta(m)
    data["meta"] = np.array(raw_meta if raw_meta is not None else json.dumps(m))
    if fits is not None or raw_fits is not None:
        f = json.loads(str(data["fits"][()]))
        data["fits"] = np.array(raw_fits if raw_fits is not None else json.dumps(fits(f)))
    for name, fn in (arrays or {}).items():
        data[name] = fn(data[name].copy())
    with open(dst, "wb") as fh:
        np.savez_compressed(fh, **data)
    return dst


def bomb_table(src: Path, dst: Path, name: str, shape: tuple, dtype=np.float32):
    """A table whose array ``name`` has ``shape`` of zeros, streamed compressed (small file, huge array)."""
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    with zipfile.ZipFile(dst, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for k, a in data.items():
            if k == name:
                continue
            with zf.open(k + ".npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, a, allow_pickle=False)
        with zf.open(name + ".npy", "w", force_zip64=True) as fh:
            hdr = {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)), "fortran_order": False, "shape": shape}
            np.lib.format.write_array_header_1_0(fh, hdr)
            remaining = int(np.prod(shape)) * np.dtype(dtype).itemsize
            block = bytes(64 << 20)
            while remaining > 0:
                n = min(remaining, len(block))
                fh.write(block[:n])
                remaining -= n
    return dst


def make_mknod(path: Path, major_minor):
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(*major_minor))
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot create a character device here ({exc})")
    return path

def write(d: Path, name: str, text: str | bytes) -> Path:
    p = d / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def sim(scene_name="s.toml", out="out.csv", *extra):
    return ["simulate", scene_name, "-o", out, "-q", *extra]


def est(sig="sig.csv", *extra, vi="0.1", table="t.npz"):
    return ["estimate", sig, "--vi", vi, "--table", table, "--json", *extra]


def cal(*extra):
    return ["calibrate", "--backend", "serial", "-q", *extra]


def base(d, a):
    """The usual inputs of a case: s.toml (scene), sig.csv (its signal), t.npz (its table)."""
    write(d, "s.toml", SCENE)
    a.copy("sig", d, "sig.csv")
    a.copy("table", d, "t.npz")


def scene_with(chain="", impurity="", impulse="velocity = 0.1", sensor=None, solver="", top="", grains=200,
               duration='"auto"'):
    sensor = sensor if sensor is not None else f"grains = [1]\nsample_interval = 0.002\nduration = {duration}"
    text = f"{top}\n[chain]\ngrains = {grains}\n{chain}\n\n[impulse]\n{impulse}\n\n[sensor]\n{sensor}\n"
    if impurity:
        text += f"\n[[impurity]]\n{impurity}\n"
    if solver:
        text += f"\n[solver]\n{solver}\n"
    return text


def scene_case(text, make_args=None, contains=(), expect="error", timeout=DEFAULT_TIMEOUT, check_ok=None,
               allow=()):
    """The setup of a case that writes ``text`` as ``hostile.toml`` beside the usual inputs and runs
    ``make_args()`` (default: ``simulate hostile.toml``)."""
    def setup(d, a, fx):
        base(d, a)
        write(d, "hostile.toml", text)
        args = make_args() if make_args else sim("hostile.toml")
        return Call(args, msg_contains=contains, expect=expect, timeout=timeout, check_ok=check_ok, allow=allow)
    return setup


def field_scene(section, key, value):
    """The shared scene with ``section.key = value`` (TOML source text of the value)."""
    sections = {"chain": {"grains": "200"}, "impurity": {"depth": "80", "count": "5", "mass": "0.5"},
                "impulse": {"velocity": "0.1"},
                "sensor": {"grains": "[1]", "sample_interval": "0.002", "duration": '"auto"'}, "solver": {}}
    sections[section][key] = value
    out = []
    for name, kv in sections.items():
        if not kv:
            continue
        out.append(f"[[{name}]]" if name == "impurity" else f"[{name}]")
        out += [f"{k} = {v}" for k, v in kv.items()]
        out.append("")
    return "\n".join(out)


def partial_case(make_args, prep=None, contains=()):
    """The setup of a case that runs ``make_args(d)`` on the usual inputs after ``prep(d)``."""
    def setup(d, a, fx):
        base(d, a)
        if prep:
            prep(d)
        return Call(make_args(d), msg_contains=contains)
    return setup


def mkdir_existing(d):
    """An existing directory ``existing`` in the case's directory."""
    (d / "existing").mkdir()
