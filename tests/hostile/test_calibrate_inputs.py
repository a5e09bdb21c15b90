"""Hostile ``calibrate`` inputs: grids of 1e9 runs (c2), specs with extreme or ill-typed values (c3, c5: the
message names the field), non-integer depths (c4), and checkpoint directories without a readable manifest
(c5)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar
from tests.hostile.inputs import HUGE_INT, base, cal, partial_case, write

CASES: list[Case] = []
case = registrar(CASES)


GRIDS = {
    "vi-geometric-1e9": ["--vi", "0.01:0.1:1000000000g"],
    "depths-1-to-1e12": ["--depths", "1:1e12:1"],
    "depths-step-1e-9": ["--depths", "20:180:1e-9"],
    "impurity-mass-geometric-1e8": ["--impurity-mass", "0.1:0.9:100000000g"],
    "runs-161000": ["--vi", "0.01:0.1:1000g", "--depths", "20:180:1"],
}
for _name, _flags in GRIDS.items():
    case("c2", f"calibrate-grid-{_name}",
         (lambda flags: lambda d, a, fx: (base(d, a), Call(cal("--scene", "s.toml", *flags, "--out", "t2.npz"))
                                          )[1])(_flags),
         slow=_name in ("depths-step-1e-9", "impurity-mass-geometric-1e8"))
case("c2", "calibrate-spec-grid-string-1e9",
     lambda d, a, fx: (write(d, "big.toml", '[calibration]\nvi = "0.01:0.1:1000000000g"\n[scene.chain]\n'
                                            'grains = 200\n'),
                       Call(cal("--spec", "big.toml", "--out", "t2.npz")))[1])


SPECS = {
    "calibration-is-array": "calibration = [1, 2]\n",
    "scene-is-int": "scene = 5\n[calibration]\nvi = [0.1]\n",
    "calibration-scene-is-int": "[calibration]\nscene = 5\nvi = [0.1]\n",
    "solver-dt-1e-300": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nsolver = { method = \"srkn4\", dt = 1e-300 }\n"
                        "[scene.chain]\ngrains = 100\n",
    "template-length-1e12": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\ntemplate = { dt = 0.01, pre = 0.2, "
                            "length = 1e12 }\n[scene.chain]\ngrains = 100\n",
    "template-dt-1e-300": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\ntemplate = { dt = 1e-300, pre = 0.0, "
                          "length = 1.6 }\n[scene.chain]\ngrains = 100\n",
    "sample-interval-1e-300": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nsample_interval = 1e-300\n"
                              "[scene.chain]\ngrains = 100\n",
    "count-above-1e308": f"[calibration]\nvi = [0.1]\ndepths = [20, 40]\ncount = {HUGE_INT}\n"
                         "[scene.chain]\ngrains = 100\n",
    "backscatter-offset-above-1e308": f"[calibration]\nvi = [0.1]\ndepths = [20, 40]\nbackscatter_offset = "
                                      f"{HUGE_INT}\n[scene.chain]\ngrains = 100\n",
    "depths-above-1e308": f"[calibration]\nvi = [0.1]\ndepths = [20, {HUGE_INT}]\n[scene.chain]\ngrains = 100\n",
    "vi-denormal": "[calibration]\nvi = [5e-324]\ndepths = [20, 40]\n[scene.chain]\ngrains = 100\n",
    "exponent-above-1e308": f"[calibration]\nexponent = {HUGE_INT}\nvi = [0.1]\ndepths = [20, 40]\n[scene.chain]\ngrains = 100\n",
    "mass-ratio-1e308": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nmass_ratios = [1e308]\n"
                        "[scene.chain]\ngrains = 100\n",
    "fit-is-array": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nfit = [1, 2]\n[scene.chain]\ngrains = 100\n",
}
for _name, _text in SPECS.items():
    case("c3", f"spec-{_name}",
         (lambda text: lambda d, a, fx: (write(d, "hostile.toml", text),
                                         Call(cal("--spec", "hostile.toml", "--out", "t2.npz"), timeout=30))[1])(_text))


def _parts_case(manifest: str | None, resume=True):
    def setup(d, a, fx):
        base(d, a)
        parts = d / "t2.npz.parts"
        parts.mkdir()
        with np.load(a.snap) as z:    # any small valid .npz as a finished checkpoint
            np.savez(parts / "pristine-0.npz", t=z["t"][:3])
        if manifest is not None:
            (parts / "manifest.json").write_text(manifest)
        args = cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20,40", "--out", "t2.npz",
                   *(["--resume"] if resume else []))
        return Call(args, msg_contains=("manifest",), timeout=30)
    return setup


case("c5", "resume-missing-manifest", _parts_case(None))
case("c5", "resume-corrupt-manifest", _parts_case("{not json"))
case("c5", "resume-manifest-not-an-object", _parts_case("[1, 2]"))


SPEC_TYPES = {
    "fit-depth_min-string": ('fit = { depth_min = "a" }', ("depth_min", "depth min")),
    "fit-mass_ratio-string": ('fit = { mass_ratio = "a" }', ("mass_ratio", "mass ratio")),
    "fit-reference_vi-string": ('fit = { reference_vi = "a" }', ("reference_vi", "reference vi")),
    "template-dt-string": ('template = { dt = "a" }', "dt"),
    "template-length-string": ('template = { length = "a" }', "length"),
    "solver-dt-string": ('solver = { dt = "fast" }', "dt"),
    "count-string": ('count = "5"', "count"),
    "sample_interval-string": ('sample_interval = "x"', "sample_interval"),
    "backscatter_offset-string": ('backscatter_offset = "x"', "backscatter_offset"),
    "impurity_contact_ratio-string": ('impurity_contact_ratio = "x"', ("impurity_contact_ratio",
                                                                        "impurity contact ratio")),
}
for _name, (_line, _field) in SPEC_TYPES.items():
    case("c5", f"spec-type-names-field-{_name}",
         (lambda line, fld: lambda d, a, fx: (write(d, "hostile.toml", f"[calibration]\nvi = [0.1]\ndepths = [20, 40]\n"
                                                                        f"{line}\n[scene.chain]\ngrains = 100\n"),
                                              Call(cal("--spec", "hostile.toml", "--out", "t2.npz"),
                                                   msg_contains=(fld,), timeout=30))[1])(_line, _field),
         slow=_name in ("fit-reference_vi-string", "template-length-string", "sample_interval-string",
                        "backscatter_offset-string"))


MINOR = {
    "depths-10.5": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "10.5", "--out", "t2.npz"),
    "depths-list-halves": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20.5,40.5",
                                        "--out", "t2.npz"),
    "depths-step-7.5": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20:60:7.5", "--out", "t2.npz"),
}
for _name, _fn in MINOR.items():
    case("c4", f"minor-{_name}", partial_case(lambda d, fn=_fn: fn(d)))


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
