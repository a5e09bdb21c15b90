"""Fit a record's medium from its head wave: stiffness scale, dashpot damping, impulse and contact exponent.

A surface record's first time unit (the *head wave*: the impulse entering the top few dozen grains, long before
any buried echo returns) is fixed by the medium alone. :func:`fit_medium` fits, by simulating a short chain
(:data:`HEAD_GRAINS` grains; the light cone leaves ~50 of them active) at a fixed fine step, so that the model
is smooth in its parameters, with :func:`scipy.optimize.least_squares`:

* the stiffness scale ``s = a / a_table`` (grain mass and gravity as in the table's medium: by the chain's
  exact similarity only ``a/m`` is identifiable from a record), the contact dashpot ``γ`` (with ``s``: a
  stiffness-only fit reads damping as softening) and the impulse ``vᵢ`` (a told value is only the start),
* optionally the masses of the top ``top_masses`` grains (a disordered chain's head wave is dominated by the
  top grains' own masses, which say nothing about the mean medium the echo crosses),
* and, when not given, the exponent among the shipped tables' (smallest head-wave misfit).

Uncertainties are the Gauss–Newton covariance ``σ̂²(JᵀJ)⁻¹``: ``σ̂²`` is the residual variance (or the told
noise, if larger) plus a model-error floor :data:`MODEL_ERROR`·vᵢ, multiplied by the residual's correlation
inflation ``1 + 2Σρ_k`` (the residual of a disordered or mis-modelled medium is smooth, not white), plus the
systematic term ``δδᵀ`` of the automatic step's coherent head-wave error (a simulated record's; ``δ`` is its
projection on the parameters, ~6e-5 in ``ln s``, which white-noise σ² alone let bias ``s`` by up to 2σ on
quiet records). 90 % intervals are ±1.645σ in ``ln s``, ``γ`` (clipped at 0) and ``vᵢ``.

At a fixed arrival time a medium ``s`` times stiffer puts an echo deeper: with ``p = n − 1`` its time scale is
``s^(-1/(2p))``, so ``∂d/∂ln s = T/(2p·T'(d))`` on the linear round trip ``T(d)`` (``d ∝ s^0.4`` for Hertz);
:meth:`MediumFit.depth_sigma` carries the stiffness uncertainty into depth with it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..physics import equilibrium as eq
from ..base.errors import EstimateError
from ..base.stats import Z90
from ..scene.schema import Impulse, Impurity, Scene, Sensor, Solver
from ..io.signal import as_signal
from .codes import CodedWarning
from .headwave import HEAD_GRAINS, head_window_samples
from .noise_prior import record_noise, residual_beyond_noise
from .simmodel import map_pairwise

#: Exponents of the shipped tables (tried when the exponent is not given).
EXPONENTS = (2.5, 3.0, 3.5, 4.0)
#: Head-wave window end, in the table medium's time (rescaled to the record's once ``s`` is known).
WINDOW_END = 0.95
#: Fixed step of every fitted-medium simulation: the dashpot is first order in dt (effective
#: ``γ·(1 + 7.4·dt)``), so damped media are simulated at this one fine step; srkn4's own error is ~1e-7·vᵢ.
FINE_DT = 5e-4
#: Model-error floor per vᵢ added to the head-wave residual σ: the fine-step model's own error (~1e-7·vᵢ)
#: with margin. The automatic step's coherent error is carried apart, as a systematic term (:func:`_step_shift`);
#: a white floor at its size (4e-5) made quiet fine-step records' γ intervals ~10× too wide and still missed
#: quiet automatic-step records' s.
MODEL_ERROR = 2e-6
#: Head-wave RMS residual per vᵢ beyond the white noise above which the medium is not one the model describes.
DISORDER_RESIDUAL = 1e-3
#: Dashpots below this are treated as none.
DAMPING_NEGLIGIBLE = 1e-6
#: xtol, ftol and gtol of the head-wave least squares: converged fits then move by ~1e-6 of their σ at most
#: (1e-12 cost 5–20 % more simulations for no visible change).
LSQ_TOL = 1e-10


@dataclass(frozen=True)
class MediumFit:
    """Result of :func:`fit_medium` (the table medium's program units; intervals are 90 %).

    Attributes
    ----------
    exponent : float
        Chosen (or given) contact exponent n.
    stiffness_scale, stiffness_scale_interval : float, (float, float)
        ``s = a_record / a_table``.
    damping, damping_interval : float, (float, float)
        Contact dashpot coefficient γ (force per overlap rate).
    vi, vi_interval : float, (float, float)
        Impulse velocity.
    fitted_window : (float, float)
        First and last fitted sample times.
    residual_rms : float
        RMS head-wave residual (velocity units).
    sigma_log_s, sigma_damping, sigma_vi : float
        One-σ uncertainties (correlation-inflated).
    inflation : float
        The correlation inflation applied.
    top_mass_factors : tuple of float
        Fitted masses of the top grains over the table's grain mass (empty unless fitted).
    exponent_misfit : dict
        Head-wave RMS residual per tried exponent.
    table_scene : Scene
        The table's base scene the scale refers to.
    clutter_level : float or None
        Clutter RMS per vᵢ (set by the clutter scan; None until then).
    n_evaluations : int
        Head-wave simulations run.
    wall_time : float
        Seconds spent.
    message : str
        The words of ``warnings``, joined.
    covariance : tuple
        3×3 covariance of ``(ln s, γ, vᵢ)`` (nested tuples; the γ row and column are 0 when γ is not fitted).
    stiffness_basis : str
        ``"fitted"``: ``s`` is the head wave's; ``"table"``: a disordered record read with the table's
        stiffness (:func:`~minefinder.inversion.medium_select.choose_stiffness`).
    head_wave_stiffness : float or None
        The head wave's own fitted ``s`` when the table's was chosen (``stiffness_basis = "table"``), else None.
    white_noise : float
        The record's white-noise σ (:func:`~.noise_prior.record_noise`; 0 when unmeasured), velocity units.
    head_samples, head_parameters : int
        Samples of the head-wave residual and parameters fitted to them. ``warnings``: the CodedWarnings the
        fit adds to an estimate's.
    """

    exponent: float
    stiffness_scale: float
    stiffness_scale_interval: tuple
    damping: float
    damping_interval: tuple
    vi: float
    vi_interval: tuple
    fitted_window: tuple
    residual_rms: float
    sigma_log_s: float
    sigma_damping: float
    sigma_vi: float
    inflation: float
    top_mass_factors: tuple
    exponent_misfit: dict
    table_scene: Scene = field(repr=False)
    clutter_level: float | None = None
    n_evaluations: int = 0
    wall_time: float = 0.0
    message: str = ""
    covariance: tuple = ()
    stiffness_basis: str = "fitted"
    head_wave_stiffness: float | None = None
    warnings: tuple = ()           # what the fit adds to an estimate's warnings (CodedWarning)
    white_noise: float = 0.0
    head_samples: int = 0
    head_parameters: int = 0

    @property
    def time_factor(self) -> float:
        """``s^(1/(2p))``: table time per record time, and table velocity per record velocity."""
        return self.stiffness_scale ** (1.0 / (2.0 * (self.exponent - 1.0)))

    @property
    def disordered(self) -> bool:
        """The head wave differs from every ordered medium beyond :data:`DISORDER_RESIDUAL`, beyond what the
        record's white noise explains (:func:`~.noise_prior.residual_beyond_noise`)."""
        return residual_beyond_noise(self.residual_rms, self.white_noise, self.head_samples,
                                     self.head_parameters) > DISORDER_RESIDUAL * self.vi

    @property
    def damped(self) -> bool:
        """A dashpot the head wave establishes: above :data:`DAMPING_NEGLIGIBLE` and its 90 % interval clear
        of 0. A γ consistent with none (noise fits a little) is modelled as none: a damped model needs the fine
        step, ~12× the simulations' cost, for a loss the record does not show."""
        return (self.damping > max(DAMPING_NEGLIGIBLE, Z90 * self.sigma_damping)) and not self.disordered

    def scene(self, *, depth: int | None = None, mass: float = 0.5, count: int = 5, duration=30.0,
              sample_interval: float | None = None) -> Scene:
        """The fitted (ordered) medium as a scene: the table's base scene with ``a × s``, damping γ and vᵢ.

        Parameters
        ----------
        depth, mass, count : optional
            An impurity run to bury in it (none by default).
        duration : float or "auto"
        sample_interval : float, optional
            Default: the table scene's.

        Returns
        -------
        Scene
            Damped media use srkn4 at :data:`FINE_DT` (commensurate with the sample interval).
        """
        base = self.table_scene
        ch = base.chain
        gamma = self.damping if self.damped else 0.0
        ds = float(sample_interval or base.sensor.sample_interval)
        solver = Solver("srkn4", ds / math.ceil(ds / FINE_DT - 1e-9)) if gamma > 0 else Solver()
        imps = (Impurity(depth=int(depth), count=count, mass=mass * ch.mass),) if depth else ()
        chain = replace(ch, contact_coefficient=ch.contact_coefficient * self.stiffness_scale,
                        wall_contact_coefficient=None if ch.wall_contact_coefficient is None
                        else ch.wall_contact_coefficient * self.stiffness_scale,
                        exponent=self.exponent, damping=gamma, material=None, wall_material=None)
        return replace(base, chain=chain, impurities=imps, impulse=Impulse(self.vi),
                       sensor=Sensor(sample_interval=ds, duration=duration), solver=solver)

    def mapped_scene(self) -> Scene:
        """The fitted medium seen through the exact similarity onto the table's medium (``f`` = :attr:`time_factor`;
        record mapped by ``t·f``, ``v·f``, overlaps by ``f²``): damping ``γ/f``, or the viscoelastic law's ``η/f²``."""
        ch, law_power = self.table_scene.chain, 2 if self.table_scene.chain.damping_law == "viscoelastic" else 1
        gamma = self.damping / self.time_factor ** law_power if self.damped else 0.0
        return replace(self.table_scene, chain=replace(ch, exponent=self.exponent, damping=gamma),
                       impurities=(), impulse=Impulse(self.vi * self.time_factor))

    def depth_log_s(self, depth: float) -> float:
        """``∂d/∂ln s`` (grains) at ``depth`` and a fixed arrival time."""
        return depth_log_s_derivative(self.table_scene, self.exponent, depth)

    def depth_sigma(self, depth: float) -> float:
        """One-σ depth uncertainty (grains) from the stiffness scale at ``depth``: ``|∂d/∂ln s|·σ_ln s``."""
        return abs(self.depth_log_s(depth)) * self.sigma_log_s

    def to_dict(self) -> dict:
        """The ``medium`` block of an estimate's JSON."""
        return {"stiffness_scale": self.stiffness_scale,
                "stiffness_scale_interval": list(self.stiffness_scale_interval),
                "damping": self.damping, "damping_interval": list(self.damping_interval),
                "exponent": self.exponent, "vi": self.vi, "clutter_level": self.clutter_level,
                "fitted_window": list(self.fitted_window), "stiffness_basis": self.stiffness_basis}

    def summary(self) -> str:
        lo, hi = self.stiffness_scale_interval
        glo, ghi = self.damping_interval
        return (f"medium (n = {self.exponent:g}): stiffness x{self.stiffness_scale:.4f} [{lo:.4f}, {hi:.4f}], "
                f"damping {self.damping:.3g} [{glo:.3g}, {ghi:.3g}], vi {self.vi:.5g}; head-wave residual "
                f"{self.residual_rms / self.vi:.2g}·vi")


def depth_log_s_derivative(table_scene: Scene, exponent: float, depth: float) -> float:
    """``∂d/∂ln s`` (grains) at a fixed arrival time, on the table medium's linear round trip."""
    ch = table_scene.chain
    p = exponent - 1.0
    tt = eq.chain_travel_time(np.full(ch.grains, ch.mass), ch.contact_coefficient, exponent, ch.gravity, ch.top_load)
    j = np.arange(1, ch.grains + 1, dtype=float)
    T = float(np.interp(depth, j, tt))
    dT = float(np.interp(depth, j[1:-1], (tt[2:] - tt[:-2]) / 2.0))
    return T / (2.0 * p * dT) if dT > 0 else 0.0


class _HeadModel:
    """Head wave of one exponent on the record's grid: ``model(ln s, γ, vᵢ, ln top masses) -> v``."""

    def __init__(self, base: Scene, exponent, ds, n_samples, grains, dt):
        self.base, self.exponent, self.ds, self.n = base, exponent, ds, n_samples
        self.grains = min(grains, base.chain.grains)
        self.dt = ds / math.ceil(ds / dt - 1e-9)
        self.calls = 0

    def _chain(self, log_s, gamma, grains):
        ch = self.base.chain
        return replace(ch, grains=grains, contact_coefficient=ch.contact_coefficient * math.exp(log_s),
                       wall_contact_coefficient=None, exponent=self.exponent, damping=max(gamma, 0.0),
                       mass_spread=0.0, diameter_spread=0.0, material=None, wall_material=None)

    def __call__(self, log_s, gamma, vi, log_top=(), dt=None):
        from ..forward.simulate import simulate

        self.calls += 1
        ch = self.base.chain
        imps = tuple(Impurity(depth=k + 1, count=1, mass=ch.mass * math.exp(x)) for k, x in enumerate(log_top))
        sc = replace(self.base, chain=self._chain(log_s, gamma, self.grains), impurities=imps,
                     impulse=Impulse(vi), sensor=Sensor(sample_interval=self.ds, duration=(self.n - 1) * self.ds),
                     solver=Solver("srkn4", self.dt if dt is None else dt))
        return simulate(sc).v[: self.n]

    def auto_dt(self, log_s, gamma, vi) -> float:
        """The largest automatic step of a simulated record of this medium: the short chain's (a longer chain's
        deeper, stiffer contacts only lower the stability limit; the impulse's own bound caps both)."""
        from ..forward.solver import resolve_solver

        sc = replace(self.base, chain=self._chain(log_s, gamma, self.grains), impurities=(),
                     impulse=Impulse(vi), sensor=Sensor(sample_interval=self.ds, duration=(self.n - 1) * self.ds),
                     solver=Solver())
        return float(resolve_solver(sc)[1])


def _step_shift(model, x, unpack, J, sel, parallel=True) -> np.ndarray:
    """Parameter shift ``(JᵀJ)⁻¹Jᵀ(v_auto − v_fine)`` that the automatic step's head-wave error would cause.

    A record made by the simulator at its automatic step carries that step's error (~7e-6·vᵢ RMS in the head
    wave). It is coherent: it does not average down with the samples as white noise does, and projected on the
    parameters it shifts ``ln s`` by ~6e-5 at any noise level, more than the white-noise σ of a quiet record.
    Its square enters the covariance as a systematic term (its sign is unknown for a record of another origin).
    The error is that of the contact forces, taken undamped: a damped medium is simulated at a fine step (the
    automatic step's dashpot is first order in dt, which the simulator itself warns of).
    """
    ls, _, vi, top = unpack(x)
    dt_auto = model.auto_dt(ls, 0.0, vi)
    if dt_auto <= model.dt * (1.0 + 1e-9):
        return np.zeros(x.size)
    v_auto, v_fine = map_pairwise(lambda step: model(ls, 0.0, vi, top, dt=step), (dt_auto, None), parallel)
    e = (v_auto - v_fine)[sel]
    return np.linalg.lstsq(J, e, rcond=None)[0]


def _inflation(r) -> float:
    """Variance inflation ``1 + 2Σρ_k`` of a correlated residual (ρ summed to its first zero crossing)."""
    r = np.asarray(r, float) - np.mean(r)
    n = r.size
    if n < 8 or not np.any(r):
        return 1.0
    f = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n]
    ac = ac / ac[0]
    s = 0.0
    for k in range(1, n // 4):
        if ac[k] <= 0:
            break
        s += ac[k]
    return float(min(max(1.0 + 2.0 * s, 1.0), n / 4.0))


def _fit_one(model, sel, v_w, vi0, fit_damping, top_masses, scale_vi, start=None, parallel=True):
    """Coarse stiffness scan, then least squares for one exponent: ``(x, J, residual, unpack)``.

    ``start``: a parameter vector (this function's layout) to start the least squares from instead of the scan.
    """
    from scipy.optimize import least_squares

    if start is None:
        grid = np.linspace(math.log(0.2), math.log(5.0), 33)
        cost = map_pairwise(lambda g: np.sum((model(g, 0.0, vi0)[sel] - v_w) ** 2), grid, parallel)
        x0s = float(grid[int(np.argmin(cost))])
    k = top_masses

    def unpack(x):
        if fit_damping:
            return x[0], x[1], x[2], tuple(x[3:3 + k])
        return x[0], 0.0, x[1], tuple(x[2:2 + k])

    last = {}

    def resid(x):
        key = np.asarray(x, float).tobytes()
        r = last.get(key)
        if r is None:
            ls, g, vi, top = unpack(x)
            r = (model(ls, g, vi, top)[sel] - v_w) / scale_vi
            if len(last) > 8:
                last.clear()
            last[key] = r
        return r.copy()

    lo = [-np.inf] + ([0.0] if fit_damping else []) + [0.0] + [math.log(0.3)] * k
    hi = [np.inf] + ([np.inf] if fit_damping else []) + [np.inf] + [math.log(3.0)] * k

    def jac(x):
        # scipy's forward difference ('2-point': step √ε·max(1, |x|) signed as x, flipped away from a bound it
        # would cross), with the columns' simulations run two at a time; the residual at x is the last one.
        x = np.asarray(x, float)
        h = math.sqrt(np.finfo(float).eps) * np.where(x >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(x))
        h = np.where((x + h < lo) | (x + h > hi), -h, h)
        pts = [x + h[i] * (np.arange(x.size) == i) for i in range(x.size)]
        f0 = resid(x)
        cols = map_pairwise(resid, pts, parallel)
        return np.stack([(c - f0) / (p[i] - x[i]) for i, (c, p) in enumerate(zip(cols, pts))], axis=1)

    if start is None:
        x0 = [x0s] + ([0.01] if fit_damping else []) + [vi0] + [0.0] * k
    else:
        x0 = np.clip(np.asarray(start, float), lo, hi)
    xs = [1e-2] + ([1e-2] if fit_damping else []) + [1e-2 * vi0] + [1e-2] * k
    res = least_squares(resid, x0, jac=jac, bounds=(lo, hi), x_scale=xs, xtol=LSQ_TOL, ftol=LSQ_TOL,
                        gtol=LSQ_TOL, max_nfev=200)
    return res.x, res.jac * scale_vi, res.fun * scale_vi, unpack


def fit_medium(signal, vi: float | None = None, exponent: float | None = None, *, table_scene: Scene,
               window: float = WINDOW_END, grains: int = HEAD_GRAINS, fit_damping: bool = True,
               top_masses: int = 0, noise: float | None = None, dt: float = FINE_DT,
               start: MediumFit | None = None, parallel: bool = True) -> MediumFit:
    """Fit stiffness scale, damping and impulse (and the exponent if not given) to a record's head wave.

    Parameters
    ----------
    signal : Signal, SimulationResult or (t, v)
        Uniformly sampled top-grain velocity from the impulse (``t[0] = 0``), positive upward, in the
        table medium's program units.
    vi : float, optional
        Told impulse velocity (only the start of the fit); default ``-v[0]`` (the record's first sample is
        the kicked grain's velocity).
    exponent : float, optional
        Contact exponent; None tries :data:`EXPONENTS` and keeps the smallest head-wave misfit.
    table_scene : Scene
        The table's base scene (its grain mass, gravity and ``a`` define ``s = 1``).
    window : float
        End of the fitted window in the table medium's time (rescaled by the fitted medium's time scale, so
        every medium is fitted over the same stretch of its head wave).
    grains : int
        Length of the simulated short chain.
    fit_damping : bool
        Fit the dashpot with the stiffness.
    top_masses : int
        Also fit the masses of this many top grains (0–3; for disordered media).
    noise : float, optional
        White-noise σ of the record (velocity units); used when larger than the residual's own.
    dt : float
        Step of the head-wave model (rounded down to divide the sample interval).
    start : MediumFit, optional
        A fit of a nearby medium (same exponent) to start from: its ``s``, ``γ`` (at least 0.01) and ``vᵢ``
        replace the coarse stiffness scan, and its time scale sets the first window.
    parallel : bool
        Run the coarse scan's, the Jacobian's and the step term's simulations two at a time
        (:func:`~.simmodel.map_pairwise`); False inside a function that :func:`~.simmodel.map_pairwise` itself runs.

    Returns
    -------
    MediumFit

    Raises
    ------
    EstimateError
        A record that does not start at 0, is not uniform, is shorter than the window, or a bad argument.
    """
    clock = time.perf_counter()
    sig = as_signal(signal)
    t, v = np.asarray(sig.t, float), np.asarray(sig.v, float)
    if t.size < 16:
        raise EstimateError("the medium fit needs at least 16 samples", parameter="signal")
    ds = float(t[1] - t[0])
    if abs(t[0]) > 1e-9 * ds:
        raise EstimateError("the medium fit needs a record starting at the impulse (t = 0)", parameter="signal")
    if vi is None:
        if not v[0] < 0:
            raise EstimateError("no impulse given and the record's first sample is not a downward kick",
                                parameter="vi")
        vi = -float(v[0])
    if not (isinstance(vi, (int, float)) and math.isfinite(vi) and vi > 0):
        raise EstimateError(f"vi must be a positive number, got {vi!r}", parameter="vi")
    if not (isinstance(top_masses, int) and 0 <= top_masses <= 3):
        raise EstimateError(f"top_masses must be 0..3, got {top_masses!r}", parameter="top_masses")
    exps = EXPONENTS if exponent is None else (float(exponent),)
    scale_vi = 1e-6 * vi
    best, misfit, calls = None, {}, 0
    if start is not None and start.exponent not in exps:
        start = None
    for n in exps:
        t_hi, x_start = window, None
        if start is not None and start.exponent == n:
            t_hi = window / start.time_factor
            x_start = ([math.log(start.stiffness_scale)] + ([max(start.damping, 0.01)] if fit_damping else [])
                       + [start.vi] + [0.0] * top_masses)
        for _ in range(2):        # the window's end follows the fitted medium's own time scale
            m = head_window_samples(t_hi, t[-1], ds, 2 + fit_damping + top_masses)
            model = _HeadModel(table_scene, n, ds, m, grains, dt)
            sel = np.arange(m) >= 1           # v(0) = -vᵢ is the convention, not a measurement
            x, J, r, unpack = _fit_one(model, sel, v[:m][sel], vi, fit_damping, top_masses, scale_vi,
                                       x_start, parallel)
            calls += model.calls
            t_new = window / math.exp(x[0]) ** (1.0 / (2.0 * (n - 1.0)))
            if abs(t_new - t_hi) < 0.5 * ds:
                break
            # the refit over the rescaled window starts where this one ended (no second coarse scan)
            t_hi, x_start = t_new, x
        rms = float(np.sqrt(np.mean(r**2)))
        misfit[n] = rms
        if best is None or rms < best[0]:
            best = (rms, n, x, J, r, unpack, (ds, (m - 1) * ds), model, sel)
    rms, n, x, J, r, unpack, win, model, sel = best
    dof = max(r.size - x.size, 1)
    s2 = max(float(r @ r) / dof, float(noise) ** 2 if noise else 0.0) + (MODEL_ERROR * vi) ** 2
    infl = _inflation(r)
    c0 = model.calls
    shift = _step_shift(model, x, unpack, J, sel, parallel)
    calls += model.calls - c0
    cov = np.linalg.pinv(J.T @ J) * s2 * infl + np.outer(shift, shift)
    sd = np.sqrt(np.abs(np.diag(cov)))
    ls, g, vi_fit, top = unpack(x)
    idx = [0, 1, 2] if fit_damping else [0, None, 1]
    cov3 = tuple(tuple(0.0 if i is None or j is None else float(cov[i, j]) for j in idx) for i in idx)
    sg = float(sd[1]) if fit_damping else 0.0
    svi = float(sd[2 if fit_damping else 1])
    white = record_noise(t, v)
    white = white.sigma if white is not None else 0.0
    excess = residual_beyond_noise(rms, white, r.size, x.size)
    notes = []
    if excess > DISORDER_RESIDUAL * vi_fit:
        notes.append(CodedWarning(f"the head wave differs from every modelled ordered medium by {excess / vi_fit:.2g}"
                                  "·vi (RMS, beyond the white noise): a disordered medium, another contact law or "
                                  "a record that does not start at the impulse", "medium_disordered"))
    return MediumFit(
        exponent=float(n), stiffness_scale=math.exp(ls),
        stiffness_scale_interval=(math.exp(ls - Z90 * sd[0]), math.exp(ls + Z90 * sd[0])),
        damping=float(g), damping_interval=(max(0.0, g - Z90 * sg), g + Z90 * sg),
        vi=float(vi_fit), vi_interval=(vi_fit - Z90 * svi, vi_fit + Z90 * svi), fitted_window=win,
        residual_rms=rms, sigma_log_s=float(sd[0]), sigma_damping=sg, sigma_vi=svi, inflation=infl,
        top_mass_factors=tuple(math.exp(q) for q in top), exponent_misfit=misfit, table_scene=table_scene,
        n_evaluations=calls, wall_time=time.perf_counter() - clock, message="; ".join(notes), covariance=cov3,
        warnings=tuple(notes), white_noise=white, head_samples=int(r.size), head_parameters=int(x.size))


def pristine_background(fit: MediumFit, t) -> np.ndarray:
    """The fitted ordered medium's own pristine top velocity on the record's grid ``t`` (shape (M,)).

    One full-chain simulation: subtracting it instead of the table's pristine response also removes what
    the similarity cannot carry (the dashpot's effect on the ringing and on the wall's approach).
    """
    from ..forward.simulate import simulate

    t = np.asarray(t, float)
    p = simulate(fit.scene(duration=float(t[-1]), sample_interval=float(t[1] - t[0]))).v
    out = np.zeros(t.size)
    out[: min(p.size, t.size)] = p[: t.size]
    return out
