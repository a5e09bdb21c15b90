"""Calibration: a spec of the medium and grids → runs of the simulator → fitted laws → a table."""

from .core import (FEATURES, CalibrationSpec, PowerLawFit, assemble_table, bottom_echo_time, calibrate,
                   extract_features, run_pristine, run_point,
                   fit_common_exponent, fit_power_law, fit_table, local_slope, make_plan, parse_grid,
                   parts_directory)

__all__ = ["FEATURES", "CalibrationSpec", "PowerLawFit", "assemble_table", "bottom_echo_time", "calibrate",
           "extract_features", "run_pristine", "run_point",
           "fit_common_exponent", "fit_power_law", "fit_table", "local_slope", "make_plan", "parse_grid",
           "parts_directory"]
