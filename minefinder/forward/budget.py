"""Memory and work of a simulation, estimated from the scene before anything is allocated.

:func:`check` is called at the top of :func:`minefinder.forward.simulate`: a run that would need more memory
than the limit, or more grain-steps than the work limit, is refused with its numbers (a
:class:`~minefinder.base.errors.LimitError`) instead of dying in an allocation or running for days. The limits
are :data:`~minefinder.base.limits.DEFAULT_MAX_MEMORY` and :data:`~minefinder.base.limits.MAX_GRAIN_STEPS` unless a
caller sets others for a block of code with :func:`limits` (the command line's ``--max-memory``).
"""

from __future__ import annotations

import contextlib
import contextvars
import math
from collections.abc import Iterator
from dataclasses import dataclass, field

from ..base.limits import DEFAULT_MAX_MEMORY, MAX_GRAIN_STEPS, SECONDS_PER_GRAIN_STEP, size_text
from ..base.validate import number
from ..base.errors import LimitError, SceneError
from ..scene.schema import Scene

#: Bytes per grain of the model's and the run's per-grain arrays (about 30 float64 arrays of N).
BYTES_PER_GRAIN = 240
#: Bytes per recorded value: the trace, the time axis, the unit-converted copy, the pristine twin's trace
#: and the CSV text of the written signal.
BYTES_PER_SAMPLE = 64
#: Bytes per grain per snapshot: u and v (float64), and the archive writer's copies of both.
BYTES_PER_SNAPSHOT_VALUE = 32

_LIMITS: contextvars.ContextVar = contextvars.ContextVar("minefinder_budget_limits", default=None)


@dataclass(frozen=True)
class Budget:
    """What a run needs: ``memory`` (bytes), ``grain_steps`` (an upper bound), ``seconds`` (estimated).

    ``model`` is the :class:`~minefinder.forward.model.ChainModel` the estimate built, for the run to reuse.
    """

    grains: int
    n_steps: float
    n_samples: float
    n_snapshots: float
    memory: float
    grain_steps: float
    seconds: float
    model: object = field(default=None, repr=False, compare=False)


@contextlib.contextmanager
def limits(max_memory: float | None = None, max_grain_steps: float | None = None) -> Iterator[None]:
    """Use these limits (bytes; grain-steps) for every :func:`check` inside the block (None: the default)."""
    if max_memory is not None:
        max_memory = number(max_memory, "max_memory", error=LimitError, minimum=0, strict_min=True,
                            parameter="max_memory")
    token = _LIMITS.set((max_memory, max_grain_steps))
    try:
        yield
    finally:
        _LIMITS.reset(token)


def current_limits() -> tuple[float, float]:
    """``(max_memory, max_grain_steps)`` in force here."""
    mem, work = _LIMITS.get() or (None, None)
    return (DEFAULT_MAX_MEMORY if mem is None else mem), (MAX_GRAIN_STEPS if work is None else work)


def estimate(scene: Scene, *, snapshots: float | None = None, max_memory: float | None = None) -> Budget:
    """The memory and work of simulating ``scene`` (with snapshots every ``snapshots`` time units).

    The per-grain memory is checked against ``max_memory`` first, in closed form, so a chain too large to
    model is refused before its model is built.

    Raises
    ------
    LimitError
        The chain alone exceeds ``max_memory``.
    SceneError
        The step or the duration cannot be resolved (degenerate time scales), or ``snapshots`` is not > 0.
    """
    from .model import ChainModel
    from .solver import resolve_duration, resolve_solver

    max_memory = current_limits()[0] if max_memory is None else max_memory
    n = scene.chain.grains
    if n * BYTES_PER_GRAIN > max_memory:
        raise LimitError(f"the simulation needs {size_text(n * BYTES_PER_GRAIN)} for {n:.3g} grains; limit "
                         f"{size_text(max_memory)} (max_memory)", parameter="max_memory")
    if snapshots is not None:
        snapshots = number(snapshots, "snapshot interval", error=SceneError, minimum=0, strict_min=True)
    try:
        model = ChainModel.from_scene(scene)
        _, dt, _ = resolve_solver(scene, model)
        duration = resolve_duration(scene, model)
        n_steps = duration / dt
        n_samples = duration / scene.sensor.sample_interval + 1.0
        stride = round(snapshots / dt) if snapshots is not None else math.inf
    except SceneError:      # a refusal of the resolution itself (a SceneError is a ValueError) keeps its message
        raise
    except (ZeroDivisionError, OverflowError, ValueError, FloatingPointError):
        raise SceneError("the scene's step or duration is degenerate (check its time scales: chain.mass, "
                         "chain.contact_coefficient, chain.gravity, sensor.sample_interval, solver.dt)") from None
    if not (math.isfinite(n_steps) and math.isfinite(n_samples)):
        raise SceneError(f"the run would take {n_steps:.3g} steps of dt = {dt:.3g} over a duration of "
                         f"{duration:.3g}: not finite")
    if snapshots is not None and stride < 1:
        raise SceneError(f"the snapshot interval {snapshots:.3g} is below the step dt = {dt:.3g}: snapshots are "
                         "taken at step ends, give an interval >= dt", parameter="snapshot_interval")
    n_snaps = n_steps / stride + 1.0 if snapshots is not None else 0.0
    memory = (n * BYTES_PER_GRAIN + n_samples * (len(scene.sensor.grains) + 1) * BYTES_PER_SAMPLE
              + n_snaps * n * BYTES_PER_SNAPSHOT_VALUE)
    work = max(n_steps, 1.0) * n
    return Budget(grains=n, n_steps=n_steps, n_samples=n_samples, n_snapshots=n_snaps, memory=memory,
                  grain_steps=work, seconds=work * SECONDS_PER_GRAIN_STEP, model=model)


def check(scene: Scene, *, snapshots: float | None = None) -> Budget:
    """:func:`estimate`, then refuse a run above the limits in force (:func:`current_limits`).

    Raises
    ------
    LimitError
        Memory above ``max_memory`` (the message splits it into grains, samples and snapshots) or work above
        ``max_grain_steps`` (with the estimated run time).
    """
    max_memory, max_work = current_limits()
    b = estimate(scene, snapshots=snapshots, max_memory=max_memory)
    if b.memory > max_memory:
        snaps = f", {b.n_snapshots:.3g} snapshots" if b.n_snapshots else ""
        raise LimitError(f"the simulation needs {size_text(b.memory)} ({b.grains:.3g} grains, {b.n_samples:.3g} "
                         f"samples x {len(scene.sensor.grains)} sensors{snaps}); limit {size_text(max_memory)} "
                         "(max_memory)", parameter="max_memory")
    if b.grain_steps > max_work:
        raise LimitError(f"the simulation needs up to {b.grain_steps:.3g} grain-steps ({b.n_steps:.3g} steps of "
                         f"{b.grains} grains), about {b.seconds / 3600:.3g} h; limit {max_work:.3g} grain-steps "
                         "(use a larger solver.dt or a shorter sensor.duration)")
    return b
