"""The compiled upper-stage flight segment (numba): SciPy's DOP853 step for step, with
solve_ivp's event location.

:mod:`tsto_mdo.trajectory.upper_stage_flight` chains burn 1, the coast and burn 2; this
module flies one of them from a start state to its first terminal event.

* Physics: :func:`~tsto_mdo.trajectory.upper_stage_equations.upper_stage_rates` (Eq. 3.14,
  3.16-3.18, 3.24-3.25), the hold and the linear-tangent steering of the same module and the
  apsis event of :func:`tsto_mdo.physics.orbits.apsis_crossing`, compiled in from their own
  modules (no second copy).
* Integrator: ``scipy.integrate.solve_ivp(method="DOP853")``: the tableau of
  ``scipy.integrate._ivp.dop853_coefficients`` (read from SciPy, not copied), its combined
  3rd/5th-order error norm, the step controller (safety 0.9, factors 0.2-10, no growth
  right after a rejection, minimum step 10 ulp), the initial step of Hairer-Norsett-Wanner
  II.4, the 7th-order dense output (3 extra stages, computed only on a step where an event
  changed sign, or on every step when the history is kept), sign-change detection with
  directions and each root by Brent's method on the dense output to 4 eps; so the steps and
  the located events are SciPy's (a test integrates the same rates through solve_ivp).

Compilation is cached on disk (``cache=True``); numba keys a cached function on its own
file, so the entries are closures over a digest of the sources compiled in from other
modules (as :mod:`tsto_mdo.trajectory.flight_kernel` does).
"""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dop

from ..environment import gravity as _grav_mod
from ..physics import orbits as _orbits_mod
from ..physics.orbits import MU_EQ314, apsis_crossing
from . import flight_kernel as _fk_mod
from . import losses as _loss_mod
from . import upper_stage_equations as _eq_mod
from .flight_kernel import brent_step
from .upper_stage_equations import hold_alpha, linear_tangent_alpha, upper_stage_rates

N = 8  # state size
# the segment's parameters (one float array)
P_THRUST, P_MDOT, P_MODE, P_ALPHA, P_PITCH0, P_PITCH1, P_THETA0 = range(7)
N_PAR = 7
MODE_CONST, MODE_HOLD, MODE_LAW = range(3)
# events: rows of (kind, state index, value, direction, terminal)
EV_STATE, EV_APSIS, EV_ENERGY = range(3)  # y[i] - value; apsis_crossing(r_t = value); energy
E_KIND, E_INDEX, E_VALUE, E_DIR, E_TERMINAL = range(5)
# segment status
ST_END, ST_EVENT, ST_STEP_TOO_SMALL, ST_ROOT = range(4)

N_STAGES = _dop.N_STAGES
N_EXT = _dop.N_STAGES_EXTENDED
N_DENSE = _dop.INTERPOLATOR_POWER
A = np.ascontiguousarray(_dop.A)
B = np.ascontiguousarray(_dop.B)
C = np.ascontiguousarray(_dop.C)
E3 = np.ascontiguousarray(_dop.E3)
E5 = np.ascontiguousarray(_dop.E5)
D = np.ascontiguousarray(_dop.D)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)
EPS = float(np.finfo(float).eps)
ROOT_TOL = 4.0 * EPS
ROOT_MAXITER = 100

_entry = njit(cache=True, error_model="numpy")
_jit = njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)


@_jit
def steering_alpha(par, t, y):
    """alpha of the segment's steering (a constant, the burn-2 hold or the law) [rad]."""
    mode = int(par[P_MODE])
    if mode == MODE_HOLD:
        return hold_alpha(y[0], y[2], y[3], y[4], par[P_THRUST])
    if mode == MODE_LAW:
        return linear_tangent_alpha(t, y[1], y[3], par[P_PITCH0], par[P_PITCH1], par[P_THETA0])
    return par[P_ALPHA]


@_jit
def rhs(par, t, y, dy):
    """dy/dt under the segment's steering."""
    upper_stage_rates(y, steering_alpha(par, t, y), par[P_THRUST], par[P_MDOT], dy)


@_jit
def event_at(ev, k, y):
    """Value of event k at state y (its zero is the event)."""
    kind, value = int(ev[k, E_KIND]), ev[k, E_VALUE]
    if kind == EV_APSIS:
        return apsis_crossing(y[0], y[2], y[3], value, MU_EQ314)
    if kind == EV_ENERGY:  # orbit energy relative to ``value`` (< 0)
        return (0.5 * y[2] * y[2] - MU_EQ314 / y[0] - value) / abs(value)
    return y[int(ev[k, E_INDEX])] - value


@_jit
def rms(x, scale):
    acc = 0.0
    for j in range(N):
        r = x[j] / scale[j]
        acc += r * r
    return math.sqrt(acc) / math.sqrt(N)


@_jit
def initial_step(par, t0, y0, f0, t_bound, rtol, atol):
    """SciPy's select_initial_step (Hairer, Norsett & Wanner II.4), error order 7."""
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    scale, y1, f1 = np.empty(N), np.empty(N), np.empty(N)
    for j in range(N):
        scale[j] = atol[j] + abs(y0[j]) * rtol
    d0, d1 = rms(y0, scale), rms(f0, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    for j in range(N):
        y1[j] = y0[j] + h0 * f0[j]
    rhs(par, t0 + h0, y1, f1)
    for j in range(N):
        f1[j] -= f0[j]
    d2 = rms(f1, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, interval)


@_jit
def stage(par, t, y, K, s, h, rows, cs, ytmp):
    """K[s] = f(t + c_s h, y + h sum_j a_sj K[j]) (``rows``, ``cs``: A and C)."""
    for i in range(N):
        acc = 0.0
        for j in range(s):
            acc += K[j, i] * rows[s, j]
        ytmp[i] = y[i] + acc * h
    rhs(par, t + cs[s] * h, ytmp, K[s])


@_jit
def dop_step(par, t, y, f, h, K, y_new, ytmp):
    """One DOP853 step: stages K[0..12] (K[12] = f(t + h, y_new)) and y_new."""
    for i in range(N):
        K[0, i] = f[i]
    for s in range(1, N_STAGES):
        stage(par, t, y, K, s, h, A, C, ytmp)
    for i in range(N):
        acc = 0.0
        for j in range(N_STAGES):
            acc += K[j, i] * B[j]
        y_new[i] = y[i] + h * acc
    rhs(par, t + h, y_new, K[N_STAGES])


@_jit
def error_norm(K, h, y, y_new, rtol, atol):
    """DOP853's error norm (the 5th-order estimate corrected by the 3rd)."""
    e5, e3 = 0.0, 0.0
    for i in range(N):
        scale = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
        a5, a3 = 0.0, 0.0
        for j in range(N_STAGES + 1):
            a5 += K[j, i] * E5[j]
            a3 += K[j, i] * E3[j]
        e5 += (a5 / scale) ** 2
        e3 += (a3 / scale) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * N)


@_jit
def dense(par, t_old, h, y_old, y, f, K, F, ytmp):
    """The step's 7th-order interpolant F (rows of Dop853DenseOutput)."""
    for s in range(N_STAGES + 1, N_EXT):
        stage(par, t_old, y_old, K, s, h, A, C, ytmp)
    for i in range(N):
        dyi = y[i] - y_old[i]
        F[0, i] = dyi
        F[1, i] = h * K[0, i] - dyi
        F[2, i] = 2.0 * dyi - h * (f[i] + K[0, i])
        for r in range(N_DENSE - 3):
            acc = 0.0
            for j in range(N_EXT):
                acc += D[r, j] * K[j, i]
            F[3 + r, i] = h * acc


@_jit
def dense_value(t_old, h, y_old, F, t, out):
    """The interpolant at t (Dop853DenseOutput: Horner in x and 1 - x)."""
    x = (t - t_old) / h
    for i in range(N):
        acc = 0.0
        for k in range(N_DENSE):
            acc += F[N_DENSE - 1 - k, i]
            acc *= x if k % 2 == 0 else 1.0 - x
        out[i] = acc + y_old[i]


@_jit
def event_on_step(ev, k, t_old, h, y_old, F, t, ybuf):
    dense_value(t_old, h, y_old, F, t, ybuf)
    return event_at(ev, k, ybuf)


@_jit
def root(ev, k, t_old, h, y_old, F, ybuf, a, b):
    """Zero of event k in [a, b] on the step's interpolant: Brent's method to SciPy's event
    tolerance (brentq, xtol = rtol = 4 eps, 100 iterations; the step rule is
    flight_kernel.brent_step). Returns (root, converged)."""
    fa = event_on_step(ev, k, t_old, h, y_old, F, a, ybuf)
    fb = event_on_step(ev, k, t_old, h, y_old, F, b, ybuf)
    if fa * fb > 0.0:
        return b, False
    if fa == 0.0:
        return a, True
    if fb == 0.0:
        return b, True
    c, fc, d, e = 0.0, 0.0, 0.0, 0.0
    for _ in range(ROOT_MAXITER):
        if fa != 0.0 and fb != 0.0 and (math.copysign(1.0, fa) != math.copysign(1.0, fb)):
            c, fc = a, fa
            d = e = b - a
        if abs(fc) < abs(fb):
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        tol = (ROOT_TOL + ROOT_TOL * abs(b)) / 2.0
        half = (c - b) / 2.0
        if fb == 0.0 or abs(half) < tol:
            return b, True
        d, e = brent_step(a, b, c, fa, fb, fc, d, e, half, tol)
        a, fa = b, fb
        b += e if abs(e) > tol else (tol if half > 0.0 else -tol)
        fb = event_on_step(ev, k, t_old, h, y_old, F, b, ybuf)
    return b, False


@_jit
def advance(par, t, y, f, h_abs, t_bound, rtol, atol, K, y_new, ytmp):
    """One accepted step from (t, y) (SciPy's RungeKutta._step_impl, forward in time):
    (ok, t_new, h_abs for the next step, steps tried); y_new and K hold the step."""
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    rejected, tries = False, 0
    while True:
        if h_abs < min_step:
            return False, t, h_abs, tries
        t_new = t + h_abs
        if t_new - t_bound > 0.0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        dop_step(par, t, y, f, h, K, y_new, ytmp)
        tries += 1
        err = error_norm(K, h, y, y_new, rtol, atol)
        if err < 1.0:
            factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
            if rejected:
                factor = min(1.0, factor)
            return True, t_new, h_abs * factor, tries
        h_abs *= max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)
        rejected = True


@_jit
def crossed(ev, k, g_old, g_new):
    """Did event k change sign over the step in its direction (find_active_events)?"""
    up = g_old <= 0.0 and g_new >= 0.0
    down = g_old >= 0.0 and g_new <= 0.0
    direction = ev[k, E_DIR]
    return (up and direction > 0.0) or (down and direction < 0.0) or ((up or down) and direction == 0.0)


@_jit
def store_step(steps, n, t_old, h, y_old, F):
    """Row n of the history's step table: t_old, h, y_old (N), F (N_DENSE x N); grown x2."""
    if n >= steps.shape[0]:
        bigger = np.empty((2 * steps.shape[0], steps.shape[1]))
        for r in range(steps.shape[0]):
            for c in range(steps.shape[1]):
                bigger[r, c] = steps[r, c]
        steps = bigger
    steps[n, 0], steps[n, 1] = t_old, h
    for i in range(N):
        steps[n, 2 + i] = y_old[i]
        for r in range(N_DENSE):
            steps[n, 2 + N + r * N + i] = F[r, i]
    return steps


@_jit
def handle_events(ev, g, g_new, count, t_ev, y_ev, t_old, h, y_old, F, ybuf):
    """Roots of the events that changed sign, the first occurrence of each recorded up to
    the earliest terminal root (solve_ivp's handle_events); (status, that root's time):
    ST_EVENT, ST_END if no terminal event, ST_ROOT if a root search failed."""
    n_ev = ev.shape[0]
    roots = np.full(n_ev, np.nan)
    best, found = math.inf, False
    for k in range(n_ev):
        if crossed(ev, k, g[k], g_new[k]):
            tr, ok = root(ev, k, t_old, h, y_old, F, ybuf, t_old, t_old + h)
            if not ok:
                return ST_ROOT, tr
            roots[k] = tr
            if ev[k, E_TERMINAL] > 0.0 and tr < best:
                best, found = tr, True
    for k in range(n_ev):
        if math.isnan(roots[k]) or (found and roots[k] > best):
            continue
        if count[k] == 0:
            t_ev[k] = roots[k]
            dense_value(t_old, h, y_old, F, roots[k], y_ev[k])
        count[k] += 1
    return (ST_EVENT if found else ST_END), best


STEP_COLUMNS = 2 + N + N_DENSE * N  # a history step row: t_old, h, y_old, F


@_jit
def integrate(par, t0, y0, t_bound, rtol, atol, ev, keep_steps):
    """The segment from (t0, y0) to its first terminal event or t_bound (solve_ivp's loop).
    Returns (status, t, y, event counts, first event times, states there, history steps
    (rows of STEP_COLUMNS; none unless ``keep_steps``), right-hand-side evaluations)."""
    n_ev = ev.shape[0]
    t, y, f = t0, y0.copy(), np.empty(N)
    rhs(par, t, y, f)
    h_abs = initial_step(par, t0, y, f, t_bound, rtol, atol)
    nfev = 2
    g, g_new = np.empty(n_ev), np.empty(n_ev)
    for k in range(n_ev):
        g[k] = event_at(ev, k, y)
    count, t_ev, y_ev = np.zeros(n_ev, np.int64), np.full(n_ev, np.nan), np.zeros((n_ev, N))
    K, F = np.empty((N_EXT, N)), np.empty((N_DENSE, N))
    y_new, ytmp, ybuf = np.empty(N), np.empty(N), np.empty(N)
    steps, n_steps = np.empty((64 if keep_steps else 1, STEP_COLUMNS)), 0
    while True:
        ok, t_new, h_next, tries = advance(par, t, y, f, h_abs, t_bound, rtol, atol, K, y_new, ytmp)
        nfev += 12 * tries
        if not ok:
            return ST_STEP_TOO_SMALL, t, y, count, t_ev, y_ev, steps[:n_steps], nfev
        h, have_dense, hit = t_new - t, False, False
        if keep_steps:
            dense(par, t, h, y, y_new, K[N_STAGES], K, F, ytmp)
            nfev += 3
            have_dense = True
            steps = store_step(steps, n_steps, t, h, y, F)
            n_steps += 1
        for k in range(n_ev):
            g_new[k] = event_at(ev, k, y_new)
            hit = hit or crossed(ev, k, g[k], g_new[k])
        if hit:
            if not have_dense:
                dense(par, t, h, y, y_new, K[N_STAGES], K, F, ytmp)
                nfev += 3
            status, t_end = handle_events(ev, g, g_new, count, t_ev, y_ev, t, h, y, F, ybuf)
            if status != ST_END:
                dense_value(t, h, y, F, t_end, ybuf)
                return status, t_end, ybuf.copy(), count, t_ev, y_ev, steps[:n_steps], nfev
        for k in range(n_ev):
            g[k] = g_new[k]
        for i in range(N):
            y[i], f[i] = y_new[i], K[N_STAGES, i]
        t, h_abs = t_new, h_next
        if t - t_bound >= 0.0:
            return ST_END, t, y, count, t_ev, y_ev, steps[:n_steps], nfev


def _dependency_digest() -> str:
    """Digest of the sources compiled in from other modules (numba's cache sees only this file)."""
    h = hashlib.sha256()
    for mod in (_eq_mod, _grav_mod, _loss_mod, _orbits_mod, _fk_mod):
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()


def _make_entries(digest: str):
    """The functions called from Python, each a closure over ``digest``."""
    @_entry
    def fly_segment(par, t0, y0, t_bound, rtol, atol, ev, keep_steps):
        """One segment (:func:`integrate`)."""
        _ = digest
        return integrate(par, t0, y0, t_bound, rtol, atol, ev, keep_steps)

    @_entry
    def rates_value(par, t, y):
        """dy/dt as a new array (the SciPy reference integration of the tests)."""
        _ = digest
        dy = np.empty(N)
        rhs(par, t, y, dy)
        return dy

    @_entry
    def event_value(ev, k, y):
        """Value of event k at y."""
        _ = digest
        return event_at(ev, k, y)

    @_entry
    def history(par, steps, times):
        """(states (N, len(times)), alpha there) on the kept steps' interpolants (the step
        holding each time, as solve_ivp's dense OdeSolution)."""
        _ = digest
        n = times.shape[0]
        ys, alpha = np.empty((N, n)), np.empty(n)
        y, F = np.empty(N), np.empty((N_DENSE, N))
        row, last = 0, steps.shape[0] - 1
        for k in range(n):
            while row < last and times[k] >= steps[row + 1, 0]:
                row += 1
            for r in range(N_DENSE):
                for i in range(N):
                    F[r, i] = steps[row, 2 + N + r * N + i]
            dense_value(steps[row, 0], steps[row, 1], steps[row, 2:2 + N], F, times[k], y)
            alpha[k] = steering_alpha(par, times[k], y)
            for i in range(N):
                ys[i, k] = y[i]
        return ys, alpha

    return fly_segment, rates_value, event_value, history


fly_segment, rates_value, event_value, history = _make_entries(_dependency_digest())
