"""Private numba kernels of the chain simulator.

Plain arrays in, plain arrays out; all validation, allocation and unit handling lives in
:mod:`minefinder.forward.simulate`. The integer codes (methods, exponent modes, state layout) live in
:mod:`minefinder.forward._codes`, which the Python layer reads without importing numba. Nothing here is
compiled at import time: :func:`prepare` compiles :func:`advance` for its one signature
(:data:`ADVANCE_SIGNATURE`) or loads it from numba's disk cache (``cache=True``), so later processes reuse it;
:func:`cache_is_warm` tells beforehand which of the two it will be.

State and conventions (0-based grains ``k = 0 .. N-1``, grain 0 on top):

* ``u[k]`` displacement of grain k from static equilibrium, positive upward; ``v[k]`` its velocity.
  ``u`` has ``N + 1`` entries: ``u[N]`` is the wall (or a free end) and stays 0.
* contact ``k`` lies below grain ``k`` (between grains k and k+1, or grain N-1 and the wall). Its overlap is
  ``d0[k] + u[k+1] - u[k]`` and its force ``c[k] * max(overlap, 0)**p``; ``f0[k]`` is that force at rest,
  evaluated by :func:`minefinder.forward.model.static_forces` with the very same floating-point operations. The kernel integrates the force *change*
  ``df[k] = F(overlap) - f0[k]``, so a grain at rest feels exactly zero force (gravity and any top load are
  carried by ``f0`` and never enter the hot loop) and weak impulses are not lost to round-off.
* The acceleration of grain k is ``(df[k] - df[k-1]) * invm[k]`` with ``df[-1] = 0``.
* The contact damping (``gamma > 0``: the linear dashpot ``γ·dδ/dt``, or the viscoelastic ``η·√δ·dδ/dt`` of
  Kuwabara & Kono 1987 and Brilliantov et al. 1996, its total force clamped >= 0) is linear in the velocities
  for given positions (the clamp aside). Every method treats
  it by Strang splitting: half a step of damping, the conservative step, half a step of damping, each half
  solved by the implicit midpoint rule (a tridiagonal solve). That is second order in dt and can never add
  energy, whatever ``gamma * dt / m``; ``df`` holds the conservative forces only.

Exponent modes (``mode``, see :data:`~minefinder.forward._codes.EXPONENT_MODES`): 0: p = 3/2 (Hertz,
``d*sqrt(d)``), 1: p = 2, 2: p = 5/2, 3: p = 3, 4: p = 1, 5: any other p (``d**p``, several times slower).
The mode switch sits outside the grain loops so each loop stays branch-free and vectorisable; ``fastmath``
is off so results do not depend on vector width, which keeps the active window bit-exact.
"""

from __future__ import annotations

import threading
import warnings

import numba
import numpy as np

from ._codes import (IS_GRAIN_STEPS, IS_NEXT_SAMPLE, IS_NEXT_SNAP, IS_STEP, IS_WCONE, IS_WFRONT, LAW_DASHPOT,
                     METHOD_GEAR, METHOD_SRKN, METHOD_VERLET)
from ._jitcache import KernelCacheWarning, cache_note, compile_once, dispatcher_cache_is_warm

#: Why the kernels are not cached on disk, or None when they are (see :mod:`minefinder.forward._jitcache`).
CACHE_NOTE = cache_note()
if CACHE_NOTE is not None:
    warnings.warn(CACHE_NOTE, KernelCacheWarning, stacklevel=2)
_jit = numba.njit(cache=CACHE_NOTE is None, nogil=True)

# Blanes & Moan (2002), J. Comput. Appl. Math. 142:313, Table 3, SRKN_6^b (order 4, 6 force evaluations
# per step with the first-same-as-last kick): kicks b1 a1 b2 a2 b3 a3 b4 a3 b3 a2 b2 a1 b1.
_BM_B1 = 0.0829844064174052
_BM_B2 = 0.396309801498368
_BM_B3 = -0.0390563049223486
_BM_B4 = 1.0 - 2.0 * (_BM_B1 + _BM_B2 + _BM_B3)
_BM_A1 = 0.245298957184271
_BM_A2 = 0.604872665711080
_BM_A3 = 0.5 - (_BM_A1 + _BM_A2)
SRKN_KICKS = np.array([_BM_B1, _BM_B2, _BM_B3, _BM_B4, _BM_B3, _BM_B2, _BM_B1])
SRKN_DRIFTS = np.array([_BM_A1, _BM_A2, _BM_A3, _BM_A3, _BM_A2, _BM_A1])

# Gear's 4-value predictor-corrector for second-order equations (Allen & Tildesley, Table E.1).
GEAR_C = np.array([1.0 / 6.0, 5.0 / 6.0, 1.0, 1.0 / 3.0])


@_jit
def force_change(u, d0, c, f0, mode, p, w, df):
    """Fill ``df[0:w]`` with the change of contact forces from their static values."""
    if mode == 0:
        for k in range(w):
            d = max(d0[k] + (u[k + 1] - u[k]), 0.0)
            df[k] = c[k] * (d * np.sqrt(d)) - f0[k]
    elif mode == 1:
        for k in range(w):
            d = max(d0[k] + (u[k + 1] - u[k]), 0.0)
            df[k] = c[k] * (d * d) - f0[k]
    elif mode == 2:
        for k in range(w):
            d = max(d0[k] + (u[k + 1] - u[k]), 0.0)
            df[k] = c[k] * (d * d * np.sqrt(d)) - f0[k]
    elif mode == 3:
        for k in range(w):
            d = max(d0[k] + (u[k + 1] - u[k]), 0.0)
            df[k] = c[k] * (d * d * d) - f0[k]
    elif mode == 4:
        for k in range(w):
            d = max(d0[k] + (u[k + 1] - u[k]), 0.0)
            df[k] = c[k] * d - f0[k]
    else:
        for k in range(w):
            d = max(d0[k] + (u[k + 1] - u[k]), 0.0)
            df[k] = c[k] * d**p - f0[k]


@_jit
def _kick_drift_force(u, v, df, invm, d0, c, f0, mode, p, w, kick, drift):
    """One pass of ``v += kick·a(df)``, ``u += drift·v``, then the new ``df`` at the moved positions.

    Grain k is kicked with the old forces of contacts k-1 and k and drifted; then contact k-1, both of whose
    grains have moved, gets its new force. The arithmetic is that of a kick-drift pass followed by
    :func:`force_change`, operation for operation (bit-identical results), but each array is read and
    written once per stage instead of twice. One loop per exponent mode keeps each loop branch-free.
    """
    if w == 0:
        return
    old_above = df[0]
    vk = v[0] + kick * (old_above * invm[0])
    v[0] = vk
    u_above = u[0] + drift * vk
    u[0] = u_above
    if mode == 0:
        for k in range(1, w):
            old = df[k]
            vk = v[k] + kick * ((old - old_above) * invm[k])
            v[k] = vk
            uk = u[k] + drift * vk
            u[k] = uk
            d = max(d0[k - 1] + (uk - u_above), 0.0)
            df[k - 1] = c[k - 1] * (d * np.sqrt(d)) - f0[k - 1]
            old_above = old
            u_above = uk
        d = max(d0[w - 1] + (u[w] - u[w - 1]), 0.0)
        df[w - 1] = c[w - 1] * (d * np.sqrt(d)) - f0[w - 1]
    elif mode == 1:
        for k in range(1, w):
            old = df[k]
            vk = v[k] + kick * ((old - old_above) * invm[k])
            v[k] = vk
            uk = u[k] + drift * vk
            u[k] = uk
            d = max(d0[k - 1] + (uk - u_above), 0.0)
            df[k - 1] = c[k - 1] * (d * d) - f0[k - 1]
            old_above = old
            u_above = uk
        d = max(d0[w - 1] + (u[w] - u[w - 1]), 0.0)
        df[w - 1] = c[w - 1] * (d * d) - f0[w - 1]
    elif mode == 2:
        for k in range(1, w):
            old = df[k]
            vk = v[k] + kick * ((old - old_above) * invm[k])
            v[k] = vk
            uk = u[k] + drift * vk
            u[k] = uk
            d = max(d0[k - 1] + (uk - u_above), 0.0)
            df[k - 1] = c[k - 1] * (d * d * np.sqrt(d)) - f0[k - 1]
            old_above = old
            u_above = uk
        d = max(d0[w - 1] + (u[w] - u[w - 1]), 0.0)
        df[w - 1] = c[w - 1] * (d * d * np.sqrt(d)) - f0[w - 1]
    elif mode == 3:
        for k in range(1, w):
            old = df[k]
            vk = v[k] + kick * ((old - old_above) * invm[k])
            v[k] = vk
            uk = u[k] + drift * vk
            u[k] = uk
            d = max(d0[k - 1] + (uk - u_above), 0.0)
            df[k - 1] = c[k - 1] * (d * d * d) - f0[k - 1]
            old_above = old
            u_above = uk
        d = max(d0[w - 1] + (u[w] - u[w - 1]), 0.0)
        df[w - 1] = c[w - 1] * (d * d * d) - f0[w - 1]
    elif mode == 4:
        for k in range(1, w):
            old = df[k]
            vk = v[k] + kick * ((old - old_above) * invm[k])
            v[k] = vk
            uk = u[k] + drift * vk
            u[k] = uk
            d = max(d0[k - 1] + (uk - u_above), 0.0)
            df[k - 1] = c[k - 1] * (d) - f0[k - 1]
            old_above = old
            u_above = uk
        d = max(d0[w - 1] + (u[w] - u[w - 1]), 0.0)
        df[w - 1] = c[w - 1] * (d) - f0[w - 1]
    else:
        for k in range(1, w):
            old = df[k]
            vk = v[k] + kick * ((old - old_above) * invm[k])
            v[k] = vk
            uk = u[k] + drift * vk
            u[k] = uk
            d = max(d0[k - 1] + (uk - u_above), 0.0)
            df[k - 1] = c[k - 1] * (d**p) - f0[k - 1]
            old_above = old
            u_above = uk
        d = max(d0[w - 1] + (u[w] - u[w - 1]), 0.0)
        df[w - 1] = c[w - 1] * (d**p) - f0[w - 1]


@_jit
def _viscous_coefficient(u, v, d0, c, mode, p, eta, k):
    """``η·√δ_k`` of contact ``k`` (0 when open), reduced so the total force ``c·δ**p + g·dδ/dt`` stays >= 0."""
    d = d0[k] + (u[k + 1] - u[k])
    if c[k] <= 0.0 or d <= 0.0:
        return 0.0
    sd = np.sqrt(d)
    g = eta * sd
    rate = v[k + 1] - v[k]
    if rate < 0.0:
        elastic = c[k] * (d * sd) if mode == 0 else c[k] * d**p
        if g * -rate > elastic:
            g = elastic / -rate
    return g


@_jit
def _damp(law, u, v, invm, d0, c, mode, p, gamma, w, tau, scratch):
    """Advance the velocities of grains ``0..w-1`` by ``tau`` under the contact damping alone.

    For fixed positions the damping is linear: ``m_k dv_k/dt = g_k (v_{k+1} - v_k) - g_{k-1} (v_k - v_{k-1})``,
    ``g_k = gamma`` on closed contacts (dashpot) or ``η·√δ_k`` (viscoelastic, η = ``gamma``; clamped as in
    :func:`_viscous_coefficient` with the velocities at the start), 0 on open ones; grain ``w`` (outside the
    window, or the wall) keeps its velocity. The implicit midpoint rule makes it a tridiagonal system, diagonally
    dominant, solved by the Thomas algorithm (``scratch``: shape (3, >= w): diagonal, right-hand side, g);
    second order, and the kinetic energy never grows. Row k's sub- and super-diagonal are ``-s_k g_{k-1}`` and
    ``-s_k g_k`` with ``s_k = tau/2 · invm[k]``.
    """
    if w == 0:
        return
    diag, rhs, gs = scratch[0], scratch[1], scratch[2]
    for k in range(w):
        if law == LAW_DASHPOT:
            gs[k] = gamma if (c[k] > 0.0 and d0[k] + (u[k + 1] - u[k]) > 0.0) else 0.0
        else:
            gs[k] = _viscous_coefficient(u, v, d0, c, mode, p, gamma, k)
    half = 0.5 * tau
    g_above = 0.0
    s_prev_g = 0.0
    # forward elimination; diag[k] holds the eliminated diagonal, rhs[k] the eliminated right-hand side
    for k in range(w):
        g = gs[k]
        s = half * invm[k]
        r = v[k] + s * (g * (v[k + 1] - v[k]) - g_above * (v[k] - (v[k - 1] if k > 0 else 0.0)))
        if k == w - 1:
            r += s * g * v[w]          # the implicit half of the damping to the fixed grain below
        b = 1.0 + s * (g_above + g)
        if k > 0:
            # row k's sub-diagonal -s·g_above times the previous row's super-diagonal over its pivot
            m = (s * g_above) / diag[k - 1]
            b -= m * s_prev_g
            r += m * rhs[k - 1]
        diag[k] = b
        rhs[k] = r
        s_prev_g = s * g          # minus the super-diagonal of row k
        g_above = g
    # back substitution
    x = rhs[w - 1] / diag[w - 1]
    v[w - 1] = x
    for k in range(w - 2, -1, -1):
        x = (rhs[k] + half * invm[k] * gs[k] * x) / diag[k]
        v[k] = x


@_jit
def _damping_accel(law, u, v, invm, d0, c, mode, p, gamma, k):
    """Acceleration of grain ``k`` from the damping of its two contacts."""
    below = 0.0
    above = 0.0
    if law == LAW_DASHPOT:
        if c[k] > 0.0 and d0[k] + (u[k + 1] - u[k]) > 0.0:
            below = gamma * (v[k + 1] - v[k])
        if k > 0 and c[k - 1] > 0.0 and d0[k - 1] + (u[k] - u[k - 1]) > 0.0:
            above = gamma * (v[k] - v[k - 1])
    else:
        below = _viscous_coefficient(u, v, d0, c, mode, p, gamma, k) * (v[k + 1] - v[k])
        if k > 0:
            above = _viscous_coefficient(u, v, d0, c, mode, p, gamma, k - 1) * (v[k] - v[k - 1])
    return (below - above) * invm[k]


@_jit
def _accel(df, invm, k):
    if k == 0:
        return df[0] * invm[0]
    return (df[k] - df[k - 1]) * invm[k]


@_jit
def _kick(v, df, invm, w, kick):
    prev = 0.0
    for k in range(w):
        cur = df[k]
        v[k] += kick * ((cur - prev) * invm[k])
        prev = cur


@_jit
def _front_reached(u, v, w, guard):
    """True when any of the last ``guard`` grains of the window has left rest."""
    lo = max(w - guard, 0)
    for k in range(lo, w):
        if u[k] != 0.0 or v[k] != 0.0:
            return True
    return False


@_jit
def advance(method, u, v, g2, g3, df, invm, d0, c, f0, mode, p, gamma, law, dt, n_steps_total, steps_now,
            wmax, guard, chunk, cone_time, t_end, sensors, sample_dt, traces, sens_prev, snap_stride,
            snaps_u, snaps_v, track_peaks, peak_v, peak_t, peak_locked, peak_aux, istate):
    """Advance a chain by up to ``steps_now`` steps; resumable (all state is in the arrays).

    Parameters
    ----------
    method : int
        ``METHOD_VERLET``, ``METHOD_GEAR`` or ``METHOD_SRKN`` (:mod:`~minefinder.forward._codes`).
    u, v : ndarray, shape (N+1,), (N+1,)
        Displacements and velocities (entry N is the wall and stays 0).
    g2, g3 : ndarray, shape (N+1,)
        Gear's scaled second and third derivatives (``dt**2/2 * a``, ``dt**3/6 * da/dt``); unused otherwise.
    df : ndarray, shape (N,)
        Contact force changes at the current positions (first-same-as-last storage).
    invm, d0, c, f0 : ndarray, shape (N,)
        Inverse masses, static overlaps, force coefficients ``n*a`` and static forces.
    mode, p : int, float
        Exponent mode and force exponent ``p = n - 1``.
    gamma, law : float, int
        Contact damping coefficient (γ of the dashpot, η of the viscoelastic law) and its law
        (:data:`~minefinder.forward._codes.DAMPING_LAW_CODE`); γ = 0 skips the damping pass entirely.
    dt : float
        Time step.
    n_steps_total, steps_now : int
        Steps of the whole run, and how many to do in this call.
    wmax, guard, chunk : int
        Largest window (grains), rest-guard width and growth increment of the active window.
    cone_time : ndarray, shape (N,)
        Lower bound on the time a signal needs from grain k to the top; grains with
        ``cone_time[k] > t_end - t`` cannot influence the recorded top signal any more and are frozen.
    t_end : float
        Last recorded time.
    sensors : ndarray of int64, shape (S,)
        Recorded grains.
    sample_dt : float
        Sample interval; ``traces[j]`` holds the sensors at ``t = j * sample_dt`` (cubic Hermite
        interpolation in velocity between step ends, exact at step ends).
    traces : ndarray, shape (M, S)
    sens_prev : ndarray, shape (2, S)
        Sensor velocity and acceleration at the start of the current step.
    snap_stride : int
        Store all grains every ``snap_stride`` steps into ``snaps_u``/``snaps_v`` (0: never).
    track_peaks : bool
        Track each grain's first-pass leading peak of downward velocity.
    peak_v, peak_t : ndarray, shape (N,)
    peak_locked : ndarray of bool, shape (N,)
    peak_aux : ndarray, shape (3, N)
        Per grain: the downward velocity at the previous step end, the one before the current peak and the
        first one after it (NaN until seen) — the three samples for a sub-step parabolic peak.
    istate : ndarray of int64, shape (IS_LEN,)
        Step counter, front window, cone window, next sample, accumulated grain-steps, next snapshot.
    """
    n = invm.shape[0]
    n_samples = traces.shape[0]
    n_sens = sensors.shape[0]
    step = istate[IS_STEP]
    wfront = istate[IS_WFRONT]
    wcone = istate[IS_WCONE]
    jsample = istate[IS_NEXT_SAMPLE]
    jsnap = istate[IS_NEXT_SNAP]
    grain_steps = istate[IS_GRAIN_STEPS]
    last = min(step + steps_now, n_steps_total)
    kicks = SRKN_KICKS * dt
    drifts = SRKN_DRIFTS * dt
    c0, c1, c3 = GEAR_C[0], GEAR_C[1], GEAR_C[3]
    half_dt2 = 0.5 * dt * dt
    scratch = np.empty((3, n if gamma > 0.0 else 0))   # the damping's tridiagonal solve
    while step < last:
        t0 = step * dt
        # Active window: grow while the front nears its edge; shrink once grains can no longer matter.
        if wfront < wmax and _front_reached(u, v, wfront, guard):
            wfront = min(wfront + chunk, wmax)
        while wcone > 1 and cone_time[wcone - 1] > t_end - t0:
            wcone -= 1
        w = min(wfront, wcone)
        for s in range(n_sens):
            k = sensors[s]
            sens_prev[0, s] = v[k]
            if k >= w:
                sens_prev[1, s] = 0.0
            else:
                a0 = g2[k] / half_dt2 if method == METHOD_GEAR else _accel(df, invm, k)
                if gamma > 0.0:
                    a0 += _damping_accel(law, u, v, invm, d0, c, mode, p, gamma, k)
                sens_prev[1, s] = a0
        if gamma > 0.0:
            _damp(law, u, v, invm, d0, c, mode, p, gamma, w, 0.5 * dt, scratch)
        if method == METHOD_SRKN:
            for i in range(6):
                _kick_drift_force(u, v, df, invm, d0, c, f0, mode, p, w, kicks[i], drifts[i])
            _kick(v, df, invm, w, kicks[6])
        elif method == METHOD_VERLET:
            _kick_drift_force(u, v, df, invm, d0, c, f0, mode, p, w, 0.5 * dt, dt)
            _kick(v, df, invm, w, 0.5 * dt)
        else:
            # Gear: predict (Taylor), evaluate, correct. v holds the velocity, g2/g3 the scaled derivatives.
            for k in range(w):
                u[k] += dt * v[k] + g2[k] + g3[k]
                v[k] += (2.0 * g2[k] + 3.0 * g3[k]) / dt
                g2[k] += 3.0 * g3[k]
            force_change(u, d0, c, f0, mode, p, w, df)
            prev = 0.0
            for k in range(w):
                cur = df[k]
                corr = half_dt2 * ((cur - prev) * invm[k]) - g2[k]
                prev = cur
                u[k] += c0 * corr
                v[k] += c1 * corr / dt
                g2[k] += corr
                g3[k] += c3 * corr
        if gamma > 0.0:
            _damp(law, u, v, invm, d0, c, mode, p, gamma, w, 0.5 * dt, scratch)
        grain_steps += w
        step += 1
        t1 = step * dt
        # Record sensors at every sample time in (t0, t1].
        while jsample < n_samples and jsample * sample_dt <= t1 * (1.0 + 1e-12):
            theta = (jsample * sample_dt - t0) / dt
            if theta >= 1.0 - 1e-9:
                for s in range(n_sens):
                    traces[jsample, s] = v[sensors[s]]
            else:
                th2 = theta * theta
                th3 = th2 * theta
                h00 = 2.0 * th3 - 3.0 * th2 + 1.0
                h10 = th3 - 2.0 * th2 + theta
                h01 = -2.0 * th3 + 3.0 * th2
                h11 = th3 - th2
                for s in range(n_sens):
                    k = sensors[s]
                    if k >= w:
                        a1 = 0.0
                    else:
                        a1 = g2[k] / half_dt2 if method == METHOD_GEAR else _accel(df, invm, k)
                        if gamma > 0.0:
                            a1 += _damping_accel(law, u, v, invm, d0, c, mode, p, gamma, k)
                    traces[jsample, s] = (h00 * sens_prev[0, s] + h10 * dt * sens_prev[1, s]
                                          + h01 * v[k] + h11 * dt * a1)
            jsample += 1
        if snap_stride > 0 and step % snap_stride == 0 and jsnap < snaps_u.shape[0]:
            for k in range(n):
                snaps_u[jsnap, k] = u[k]
                snaps_v[jsnap, k] = v[k]
            jsnap += 1
        if track_peaks:
            for k in range(w):
                if not peak_locked[k]:
                    s_down = -v[k]
                    if s_down > peak_v[k]:
                        peak_aux[1, k] = peak_aux[0, k]
                        peak_aux[2, k] = np.nan
                        peak_v[k] = s_down
                        peak_t[k] = t1
                    elif np.isnan(peak_aux[2, k]):
                        peak_aux[2, k] = s_down
                    peak_aux[0, k] = s_down
                    if s_down >= peak_v[k]:
                        continue
                    above_locked = k == 0 or (peak_locked[k - 1] and peak_v[k] >= 0.01 * peak_v[k - 1])
                    if s_down < 0.5 * peak_v[k] and above_locked:
                        # The pulse has passed: lock. The grain above must have locked first, on a peak of
                        # comparable size: this ignores wiggles of the exponentially small precursor ahead
                        # of the front (~1e-15 of the peak).
                        peak_locked[k] = True
    istate[IS_STEP] = step
    istate[IS_WFRONT] = wfront
    istate[IS_WCONE] = wcone
    istate[IS_NEXT_SAMPLE] = jsample
    istate[IS_GRAIN_STEPS] = grain_steps
    istate[IS_NEXT_SNAP] = jsnap
    return step


# -- the one specialisation of the entry point -------------------------------------------------------------
_f1, _f2, _i1 = numba.float64[::1], numba.float64[:, ::1], numba.int64[::1]
#: The only signature :func:`advance` is compiled for (argument order of :func:`advance`); the Python layer
#: passes exactly these types, so a process loads one overload and never compiles a second.
ADVANCE_SIGNATURE = numba.int64(
    numba.int64, _f1, _f1, _f1, _f1, _f1, _f1, _f1, _f1, _f1, numba.int64, numba.float64, numba.float64,
    numba.int64, numba.float64, numba.int64, numba.int64, numba.int64, numba.int64, numba.int64, _f1,
    numba.float64, _i1, numba.float64, _f2, _f2, numba.int64, _f2, _f2, numba.boolean, _f1, _f1, numba.boolean[::1], _f2, _i1)
_ENTRY = advance     # the dispatcher itself, whatever a caller's namespace later calls ``advance``
_PREPARE_LOCK = threading.Lock()


def cache_is_warm() -> bool | None:
    """Whether :func:`prepare` will load :func:`advance` from numba's disk cache (True) or compile it (False);
    None when it cannot tell (:func:`~minefinder.forward._jitcache.dispatcher_cache_is_warm`)."""
    return dispatcher_cache_is_warm(_ENTRY, ADVANCE_SIGNATURE.args, CACHE_NOTE)


def prepare() -> float:
    """Compile :func:`advance` for :data:`ADVANCE_SIGNATURE`, or load it from the disk cache; seconds spent.

    Further compilation is disabled afterwards, so an argument of another type raises instead of silently
    compiling a second specialisation. With ``NUMBA_DISABLE_JIT=1`` nothing is compiled (0 s).
    """
    return compile_once(_ENTRY, ADVANCE_SIGNATURE.args, _PREPARE_LOCK)
