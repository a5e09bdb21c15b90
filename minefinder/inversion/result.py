"""The result of an inversion: :class:`Estimate`, its JSON-ready dict and its human summary."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass(frozen=True)
class Estimate:
    """Result of :func:`~minefinder.inversion.estimate` (or :func:`~minefinder.inversion.estimate_from_features`).

    Depths are 1-based grain indices of the shallowest impurity grain; times and velocities are in the table's
    units. Numbers the data do not support are ``None``: no depth without a detection, no depth from a fit
    that did not converge.

    Attributes
    ----------
    detected : bool
        The matched filter's largest normalised correlation exceeds ``detection_threshold``.
    depth : float or None
        Posterior median of the depth (grains).
    depth_interval : tuple (lo, hi) or None
        5–95 % posterior quantiles of the depth (grains).
    depth_m, depth_m_interval : float, tuple or None
        The same in metres below the top grain's centre (the table's medium).
    arrival_time, arrival_time_sigma : float or None
        Fitted leading-peak time of the echo and its standard error (time units).
    peak_velocity, peak_velocity_sigma : float or None
        Fitted signed leading-peak velocity ``v_r`` and its standard error (velocity units).
    polarity : int or None
        Sign of ``v_r``: -1 (the top grain moved down first) or +1.
    reflector : {"light", "heavy"} or None
        Posterior majority of mass ratio below / above 1.
    mass_ratio, mass_ratio_interval : float, tuple or None
        Posterior median and 5–95 % quantiles of impurity mass / grain mass.
    snr : float
        Echo amplitude over the noise (the detection statistic when nothing was detected).
    noise_sigma : float
        Noise standard deviation used (velocity units).
    detection_statistic, detection_threshold, false_alarm : float
        Largest ``|z|`` of the scan, the level it had to exceed, and that level's false-alarm probability.
    depth_powerlaw : float or None
        The paper's amplitude-only power-law depth, for comparison.
    vi, exponent : float
        Impulse velocity and the table's contact exponent.
    converged : bool
        The echo fit converged (features: some calibrated point reproduces them).
    fit_rchi2, fit_misfit : float or None
        Reduced χ² of the echo fit and its RMS misfit as a fraction of the echo's peak.
    message : str
        Notes: why a number is missing, or what makes it doubtful.
    posterior_depth, posterior_pdf : ndarray, shape (K,), or None
        Depth grid (grains) and the normalised marginal posterior density on it (1/grain).
    """

    detected: bool
    depth: float | None
    depth_interval: tuple | None
    depth_m: float | None
    depth_m_interval: tuple | None
    arrival_time: float | None
    arrival_time_sigma: float | None
    peak_velocity: float | None
    peak_velocity_sigma: float | None
    polarity: int | None
    reflector: str | None
    mass_ratio: float | None
    mass_ratio_interval: tuple | None
    snr: float
    noise_sigma: float
    detection_statistic: float
    detection_threshold: float
    false_alarm: float
    depth_powerlaw: float | None
    vi: float
    exponent: float
    converged: bool = True
    fit_rchi2: float | None = None
    fit_misfit: float | None = None
    message: str = ""
    posterior_depth: np.ndarray | None = field(default=None, repr=False)
    posterior_pdf: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self, posterior: bool = False) -> dict:
        """JSON-ready dict of the fields (tuples as lists); the posterior grid only with ``posterior=True``."""
        d = asdict(self)
        d.pop("posterior_depth")
        d.pop("posterior_pdf")
        if posterior and self.posterior_depth is not None:
            d["posterior"] = {"depth": self.posterior_depth.tolist(), "pdf": self.posterior_pdf.tolist()}
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
            elif isinstance(v, np.generic):
                d[k] = v.item()
        return d

    def summary(self) -> str:
        """A short human summary (several lines)."""
        if not self.detected:
            return (f"no echo detected (statistic {self.detection_statistic:.2f} < threshold "
                    f"{self.detection_threshold:.2f} at false-alarm probability {self.false_alarm:g}; "
                    f"noise σ = {self.noise_sigma:.3g})")
        if self.depth is None:
            return f"echo detected (SNR {self.snr:.1f}) but no trustworthy depth: {self.message}"
        lo, hi = self.depth_interval
        mlo, mhi = self.mass_ratio_interval
        lines = [
            f"echo detected: SNR {self.snr:.1f}, {self.reflector} reflector "
            f"(polarity {'down' if self.polarity < 0 else 'up'} first)",
            f"depth {self.depth:.2f} grains, 90 % interval [{lo:.2f}, {hi:.2f}]"
            + (f"  ({self.depth_m * 1e3:.2f} mm)" if self.depth_m is not None else ""),
            f"mass ratio {self.mass_ratio:.3g}, 90 % interval [{mlo:.3g}, {mhi:.3g}]",
            f"arrival {self.arrival_time:.4f} ± {self.arrival_time_sigma:.2g}, leading peak "
            f"{self.peak_velocity:+.4e} ± {self.peak_velocity_sigma:.2g}",
        ]
        if self.depth_powerlaw is not None:
            lines.append(f"paper's amplitude-only power law would say depth {self.depth_powerlaw:.1f}")
        if self.message:
            lines.append(f"note: {self.message}")
        return "\n".join(lines)
