"""The accuracy-cost study: what each integrator, step, shortcut and table setting costs.

:func:`run_accuracy_cost` measures (:mod:`.forward`, :mod:`.downstream`, one measurement in :mod:`.runs`) and
judges (:mod:`.frontier`); :func:`write_results` writes the CSV, the README and the figure (:mod:`.report`, the
figure drawn by :mod:`minefinder.plotting.study`).
"""

from .downstream import (DOWNSTREAM_PROFILES, DOWNSTREAM_SEED, DOWNSTREAM_TOLERANCE, depth_errors,
                         downstream_cases, downstream_rows, downstream_settings, downstream_spec,
                         downstream_summary, every_second, stability_limit)
from .forward import (candidate_rows, drift_rows, forward_rows, impulse_load_ratio, kernel_rows, opened_contacts,
                      scaling_rows, shortcut_rows)
from .frontier import (NICE_FRACTIONS, RECOMMEND_MARGIN, STRONG_IMPULSE_RATIO, TARGET_ECHO_ERROR, auto_envelope,
                       choose_method, convergence_order, cost_at_error, envelope_constants, envelope_fraction,
                       mark_frontier, recommend_default)
from .report import (check_results, markdown_table, readme_text, write_csv, write_figure, write_readme,
                     write_results)
from .runs import (COLUMNS, METHODS, EchoRun, References, cpu_timed, echo_run, echo_window_end, energy_error,
                   machine_info, reference, sqrt_floor_ns, warm_up)
from .study import ENVELOPE_FRACTIONS, PROFILES, format_envelope, must_show, run_accuracy_cost, run_envelope

__all__ = [
    "COLUMNS", "METHODS", "PROFILES", "TARGET_ECHO_ERROR", "RECOMMEND_MARGIN", "NICE_FRACTIONS",
    "STRONG_IMPULSE_RATIO", "DOWNSTREAM_PROFILES", "DOWNSTREAM_SEED", "DOWNSTREAM_TOLERANCE",
    "run_accuracy_cost", "run_envelope", "format_envelope", "ENVELOPE_FRACTIONS", "must_show",
    "check_results", "write_results", "write_csv", "write_figure", "write_readme", "readme_text",
    "markdown_table",
    "machine_info", "warm_up", "cpu_timed", "sqrt_floor_ns", "EchoRun", "echo_run", "energy_error",
    "echo_window_end", "References", "reference",
    "forward_rows", "candidate_rows", "shortcut_rows", "scaling_rows", "drift_rows", "kernel_rows",
    "opened_contacts", "impulse_load_ratio",
    "convergence_order", "mark_frontier", "cost_at_error", "envelope_fraction", "choose_method",
    "recommend_default", "auto_envelope", "envelope_constants",
    "downstream_rows", "downstream_summary", "downstream_spec", "downstream_settings", "downstream_cases",
    "depth_errors", "stability_limit", "every_second",
]
