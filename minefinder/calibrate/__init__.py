"""Calibration: a spec of the medium and grids → runs of the simulator → fitted laws → a table.

:mod:`.spec` (what defines a table), :mod:`.runs` (what one grid point computes), :mod:`.fits` (the paper's
power laws), :mod:`.build` (the whole sweep, checkpointed, and the table), :mod:`.sweep` (backends and
checkpoints).
"""

from ..tables.laws import PowerLawFit
from .build import assemble_table, calibrate, parts_directory
from .fits import fit_common_exponent, fit_laws, fit_power_law, fit_table, local_slope
from .runs import POINT_FEATURES, Plan, bottom_echo_time, extract_features, make_plan, run_point, run_pristine
from .spec import CalibrationSpec, parse_grid
from .runs import POINT_FEATURES as FEATURES  # the old name of POINT_FEATURES, kept for one release

__all__ = ["FEATURES", "POINT_FEATURES", "CalibrationSpec", "Plan", "PowerLawFit", "assemble_table",
           "bottom_echo_time", "calibrate", "extract_features", "fit_common_exponent", "fit_laws", "fit_power_law",
           "fit_table", "local_slope", "make_plan", "parse_grid", "parts_directory", "run_point", "run_pristine"]
