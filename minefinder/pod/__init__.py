"""Detection studies: the probability of detection (POD) and depth error of the full estimate, at a stated
false-alarm probability, by Monte-Carlo on simulated records.

:func:`run` simulates ``trials`` seeded noisy records per (depth, mass ratio) and as many pristine ones, estimates
each (calibration's backends, resumable like a survey), and returns a :class:`PodResult`: POD with
Clopper–Pearson intervals, the measured false-alarm rate, the ROC at one depth and the minimum detectable mass
ratio per depth. Modules: :mod:`.trials` (one trial), :mod:`.study` (aggregation), :mod:`.figure`, :mod:`.run`.
"""

from .run import run
from .study import CELL_COLUMNS, DETECTABLE_POD, TRIAL_COLUMNS, PodResult, clopper_pearson, roc, summarise
from .trials import HIT_TOLERANCE, run_trial

__all__ = ["CELL_COLUMNS", "DETECTABLE_POD", "HIT_TOLERANCE", "TRIAL_COLUMNS", "PodResult", "clopper_pearson", "roc",
           "run", "run_trial", "summarise"]
