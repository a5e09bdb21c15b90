"""What a simulation recorded: :class:`SimulationResult` (importable without numba)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..base.errors import SceneError
from ..scene.schema import Scene
from .model import ChainModel


@dataclass
class SimulationResult:
    """What a simulation recorded.

    Attributes
    ----------
    scene : Scene
        The simulated scene (its ``units`` label the arrays).
    t : ndarray, shape (M,)
        Sample times (program time units), ``t[j] = j * sample_interval``.
    traces : ndarray, shape (M, S)
        What the sensor reports of each sensor grain at ``t``: velocities (positive upward) for the ideal sensor,
        else its quantity through its response, delay and gain (:mod:`minefinder.forward.sensor`).
    sensors : tuple of int
        1-based sensor grains, in the column order of ``traces``.
    leading_peak, leading_peak_time : ndarray, shape (N,) or None
        Per grain, the first-pass leading peak of the downward velocity (positive) and its time;
        NaN where the pulse never arrived (only with ``leading_peaks=True``).
    snapshot_times : ndarray, shape (K,) or None
    snapshot_u, snapshot_v : ndarray, shape (K, N) or None
        Displacements and velocities of all grains at ``snapshot_times``.
    method, dt : str, float
    n_steps, grain_steps, force_evaluations : int
        Steps, grain-steps (grains integrated, summed over steps) and grain force evaluations.
    max_window : int
        Deepest grain ever integrated.
    wall_time : float
        Seconds spent in the kernel (integrating; compiling or loading it is ``compile_seconds``).
    model : ChainModel
        The chain's arrays the run used.
    compile_seconds : float
        Seconds this call spent compiling the kernel, or loading it from numba's disk cache (0 when it was
        already in the process).
    warnings : list of str
        Why the automatic step's accuracy is not guaranteed for this scene (it lies outside the regime in
        which the step rule was validated); empty for ordinary scenes.
    dt_limit : float
        The method's stability-limit step for this chain (``dt / dt_limit`` is the step's fraction of it).
    striker_v : ndarray, shape (M,) or None
        The striker's velocity at ``t`` (positive upward), when the scene records it (``sensor.record_striker``).
    snapshot_striker : ndarray, shape (K, 2) or None
        The striker's displacement from its start and velocity at ``snapshot_times`` (a striker scene with
        snapshots); the snapshots of the grains leave it out.
    """

    scene: Scene
    t: np.ndarray
    traces: np.ndarray
    sensors: tuple
    method: str
    dt: float
    n_steps: int
    grain_steps: int
    force_evaluations: int
    max_window: int
    wall_time: float
    leading_peak: np.ndarray | None = None
    leading_peak_time: np.ndarray | None = None
    snapshot_times: np.ndarray | None = None
    snapshot_u: np.ndarray | None = None
    snapshot_v: np.ndarray | None = None
    model: ChainModel | None = field(default=None, repr=False)
    compile_seconds: float = 0.0
    warnings: list = field(default_factory=list)
    dt_limit: float = float("nan")
    striker_v: np.ndarray | None = None
    snapshot_striker: np.ndarray | None = None

    @property
    def v(self) -> np.ndarray:
        """Top-grain velocity (grain 1), shape (M,)."""
        return self.trace(1)

    def trace(self, grain: int) -> np.ndarray:
        """The record of 1-based ``grain`` (must be a sensor; its velocity for an ideal sensor), shape (M,)."""
        try:
            return self.traces[:, self.sensors.index(grain)]
        except ValueError:
            raise SceneError(f"grain {grain} was not recorded (sensors: {list(self.sensors)})") from None

    def energy(self) -> np.ndarray:
        """Total energy above the static state at each snapshot, shape (K,); needs snapshots. With a striker, its
        kinetic, contact and gravitational energy (:meth:`StrikerModel.energy`) is included."""
        if self.snapshot_u is None:
            raise SceneError("energy needs snapshots: simulate(..., snapshots=interval)")
        e = np.array([self.model.energy(u, v) for u, v in zip(self.snapshot_u, self.snapshot_v)])
        if self.snapshot_striker is not None:
            s, n = self.model.striker, self.model.exponent
            e += [s.energy(us, vs, float(u[0]), n) for (us, vs), u in zip(self.snapshot_striker, self.snapshot_u)]
        return e
