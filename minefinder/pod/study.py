"""From trials to the study's numbers: POD and false-alarm rate with Clopper–Pearson intervals, depth error, the
ROC at one depth and the minimum detectable mass ratio per depth."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..base.errors import EstimateError, MissingDependencyError

#: Confidence of the binomial intervals.
CONFIDENCE = 0.95
#: POD an object must reach to be called detectable.
DETECTABLE_POD = 0.9

CELL_COLUMNS = ("depth", "mass_ratio", "trials", "detections", "pod", "pod_low", "pod_high", "depth_bias",
                "depth_rmse", "failed")
TRIAL_COLUMNS = ("depth", "mass_ratio", "trial", "detected", "hit", "statistic", "threshold", "depth_estimate",
                 "depth_error", "error", "seconds")


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact (Clopper–Pearson) interval of a binomial proportion ``k / n`` (``(nan, nan)`` for ``n = 0``)."""
    if n == 0:
        return (math.nan, math.nan)
    from scipy.stats import binomtest

    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="exact")
    return (float(ci.low), float(ci.high))


def cell_row(depth, mass, trials: list[dict]) -> dict:
    """One row of ``pod.csv``: the cell's detections (hits; for the pristine cell, any detection) and errors."""
    ok = [t for t in trials if t.get("error") is None]
    k = sum(bool(t["detected"] if depth is None else t["hit"]) for t in ok)
    lo, hi = clopper_pearson(k, len(ok))
    errors = np.array([t["depth_error"] for t in ok if t["hit"] and t.get("depth_error") is not None], float)
    return {"depth": depth, "mass_ratio": mass, "trials": len(ok), "detections": k,
            "pod": k / len(ok) if ok else math.nan, "pod_low": lo, "pod_high": hi,
            "depth_bias": float(errors.mean()) if errors.size else None,
            "depth_rmse": float(np.sqrt(np.mean(errors**2))) if errors.size else None,
            "failed": len(trials) - len(ok)}


def roc(pristine: list[dict], objects: list[dict]) -> dict:
    """The ROC of the scan's statistic: false-alarm rate (pristine trials) and detection probability (object
    trials) of every threshold that is one of the observed statistics."""
    s0 = np.array([t["statistic"] for t in pristine if t.get("statistic") is not None], float)
    s1 = np.array([t["statistic"] for t in objects if t.get("statistic") is not None], float)
    if not s0.size or not s1.size:
        return {"threshold": [], "false_alarm": [], "pod": []}
    thresholds = np.unique(np.concatenate([s0, s1, [np.inf]]))[::-1]
    return {"threshold": [float(x) for x in thresholds],
            "false_alarm": [float(np.mean(s0 >= x)) for x in thresholds],
            "pod": [float(np.mean(s1 >= x)) for x in thresholds]}


@dataclass
class PodResult:
    """A detection study's results.

    Attributes
    ----------
    cells : list of dict
        ``pod.csv`` rows (:data:`CELL_COLUMNS`): one per (depth, mass ratio), then the pristine cell (depth and
        mass None), whose ``pod`` is the measured false-alarm rate.
    trials : list of dict
        ``trials.csv`` rows (:data:`TRIAL_COLUMNS`).
    false_alarm : float
        The stated false-alarm probability per record.
    roc : dict
        ``threshold``, ``false_alarm``, ``pod`` lists at ``roc_depth`` (all masses pooled).
    roc_depth : int or None
    minimum_detectable : dict
        depth → the mass ratio of least contrast (``|ln m|``) whose POD reaches :data:`DETECTABLE_POD`, or None.
    fresh, missing : int
        Trials run in this call, and trials without a result (interrupted).
    """

    cells: list = field(default_factory=list)
    trials: list = field(default_factory=list)
    false_alarm: float = math.nan
    roc: dict = field(default_factory=dict)
    roc_depth: int | None = None
    minimum_detectable: dict = field(default_factory=dict)
    fresh: int = 0
    missing: int = 0

    @property
    def pristine(self) -> dict:
        """The pristine cell's row (measured false-alarm rate and its interval)."""
        return next(c for c in self.cells if c["depth"] is None)

    def to_dataframe(self, what: str = "cells"):
        """``pod.csv`` (``what="cells"``) or ``trials.csv`` (``"trials"``) as a pandas DataFrame.

        Raises
        ------
        MissingDependencyError
            pandas is not installed (use :attr:`cells` or :attr:`trials`); an ImportError.
        EstimateError
            ``what`` is neither.
        """
        if what not in ("cells", "trials"):
            raise EstimateError(f"what must be 'cells' or 'trials', got {what!r}", parameter="what")
        try:
            import pandas as pd
        except ImportError:
            raise MissingDependencyError("to_dataframe needs pandas (pip install pandas); without it use "
                                         ".cells or .trials") from None
        if what == "trials":
            return pd.DataFrame(self.trials, columns=list(TRIAL_COLUMNS))
        return pd.DataFrame(self.cells, columns=list(CELL_COLUMNS))

    def summary(self) -> str:
        """Readable lines: the false-alarm rate against the stated one, POD per cell, the minimum detectable."""
        p = self.pristine
        lines = [f"false alarms: {p['detections']}/{p['trials']} pristine records = {p['pod']:.3g} "
                 f"[{p['pod_low']:.3g}, {p['pod_high']:.3g}] ({100 * CONFIDENCE:g} % Clopper-Pearson), stated "
                 f"{self.false_alarm:g}"]
        for c in self.cells:
            if c["depth"] is None:
                continue
            err = "" if c["depth_rmse"] is None else f", depth error {c['depth_bias']:+.2f} (rms {c['depth_rmse']:.2f})"
            lines.append(f"depth {c['depth']:>5}  mass ratio {c['mass_ratio']:<6g} POD {c['detections']}/{c['trials']}"
                         f" = {c['pod']:.3g} [{c['pod_low']:.3g}, {c['pod_high']:.3g}]{err}")
        for d, m in self.minimum_detectable.items():
            lines.append(f"minimum detectable mass ratio at depth {d}: "
                         + (f"{m:g} (POD >= {DETECTABLE_POD:g})" if m is not None else
                            f"none of the grid reaches POD {DETECTABLE_POD:g}"))
        if self.missing:
            lines.append(f"{self.missing} trials unfinished")
        return "\n".join(lines)


def summarise(trials: list[dict], depths, masses, *, false_alarm: float, roc_depth=None, fresh=0, missing=0
              ) -> PodResult:
    """Aggregate finished trials into a :class:`PodResult`."""
    cells = []
    for d in depths:
        for m in masses:
            cells.append(cell_row(d, m, [t for t in trials if t["depth"] == d and t["mass_ratio"] == m]))
    pristine = [t for t in trials if t["depth"] is None]
    cells.append(cell_row(None, None, pristine))
    minimum = {}
    for d in depths:
        good = [c["mass_ratio"] for c in cells if c["depth"] == d and c["trials"] and c["pod"] >= DETECTABLE_POD]
        minimum[d] = min(good, key=lambda m: abs(math.log(m))) if good else None
    curve = {}
    if roc_depth is not None:
        curve = roc([t for t in pristine if t.get("error") is None],
                    [t for t in trials if t["depth"] == roc_depth and t.get("error") is None])
    return PodResult(cells, trials, false_alarm, curve, roc_depth, minimum, fresh, missing)
