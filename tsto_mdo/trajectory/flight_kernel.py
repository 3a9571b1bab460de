"""The compiled first-stage flight (numba): equations of motion, guidance laws, the
Dormand-Prince 5(4) integrator with SciPy RK45's step control, and event location.

:mod:`tsto_mdo.trajectory.first_stage` chains the segments; this module flies one segment
from a start state to its first terminal event, in compiled code, and returns its samples.

* Physics: the functions of ``environment.atmosphere`` (the table read-back),
  ``environment.gravity`` (Eq. 3.14), ``physics.heating`` (Eq. 3.7) and ``trajectory.losses``
  (Eq. 3.16-3.19) are compiled in from their own modules (``register_jitable``): there is no
  second copy of them. The equations of motion (Eq. 3.1-3.5, 3.9-3.11) and the guidance laws
  exist only here.
* Integrator: the method of ``scipy.integrate.solve_ivp(method="RK45")`` step for step:
  the Dormand-Prince tableau, the RMS error norm on atol + rtol max(|y|, |y_new|), the step
  controller (safety 0.9, factors 0.2-10, no growth right after a rejection), the initial
  step of Hairer-Norsett-Wanner II.4, the quartic dense output, sign-change detection with
  directions, and each root found by Brent's method on the dense output to 4 eps, so the
  steps and the located events are SciPy's (``first_stage.simulate_first_stage(...,
  integrator="scipy")`` drives the same right-hand side through SciPy; a test compares both).
* Aero tables enter as arrays; bilinear lookup clamped at the grid edges, as
  :class:`tsto_mdo.aero.table.AeroTable`.

Errors are status codes (a compiled function raises nothing the caller can use): the
caller turns them into ``AnalysisError`` with the segment's name.

Compilation is cached on disk (``cache=True``) for the functions called from Python (the
entries: :data:`fly_segment`, :data:`event_value`, :data:`aero_coefficients`, and for the
reference path :data:`record`, :data:`rhs_value`); each one's cached code holds everything
it calls. Numba keys a cached function on its own source file only, so the entries are
closures over a digest of the sources compiled into them from other modules (a closure
variable is part of numba's cache key): editing the atmosphere, gravity, heating or loss
code recompiles instead of reusing stale machine code. The functions they call are not
cached on their own (their cache would not see those edits either).
"""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from numba import njit

from ..constants import G0, R_EARTH
from ..environment import atmosphere as _atm_mod
from ..environment import gravity as _grav_mod
from ..environment.atmosphere import atmosphere_lookup, log_density_slope_lookup
from ..environment.gravity import gravity_scalar
from ..physics import heating as _heat_mod
from ..physics.heating import stagnation_heat_flux_scalar
from . import losses as _loss_mod
from .losses import loss_rates

# state vector layout
IX, IH, IV, IG, IM, IPSI, IY, ILG, ILA, ILS, ILP, ILF = range(12)
N_STATE = 12
# The flight context is a tuple of five arrays (few arrays: a fat tuple is slow to compile):
# C_PAR: the flight constants P_*, then the current segment's guidance G_*, then the first
# error of the segment and the right-hand-side count I_*; C_MV: per-Mach rows (Mach grid,
# plume relief, alpha of max L/D [rad]); C_AV: per-alpha rows (alpha grid [rad], its sine);
# C_COEF: CL and CD (2, nM, nA); C_ATM: the atmosphere table (environment.atmosphere.TABLE)
C_PAR, C_MV, C_AV, C_COEF, C_ATM = range(5)
MV_MACH, MV_RELIEF, MV_ALPHA_LD = range(3)
AV_ALPHA, AV_SIN = range(2)
(P_S, P_FVAC, P_KAE, P_MDOT, P_KHEAT, P_N1, P_N2, P_CURV, P_PULLUP, P_HEAT_GAIN,
 P_AMAX_REENTRY, P_RHO_FACTOR) = range(12)
N_PAR = 12
(G_MODE, G_THRUST, G_BANK, G_GROUND, G_ALPHA, G_QTRACK, G_NCAP, G_FRICTION,
 G_VIRTUAL) = range(N_PAR, N_PAR + 9)
I_ERR, I_ERR_H, I_NRHS = range(N_PAR + 9, N_PAR + 12)
N_CONTEXT = N_PAR + 12
MODE_FIXED, MODE_MAX_LD, MODE_CLIMB, MODE_HOLD, MODE_HEAT_TRACK = range(5)
ERR_ALTITUDE = 1.0
# event kinds: (kind, state index, value)
EV_STATE, EV_TIME, EV_OFF_FLOOR, EV_DLNQ, EV_HEAT, EV_TRACK_END, EV_MACH = range(7)
# segment status
ST_CAP, ST_EVENT, ST_STEP_TOO_SMALL, ST_ALTITUDE, ST_ROOT_SIGN, ST_ROOT_CONV = range(6)

H_ATM_LO, H_ATM_HI = -4999.0, 999e3  # open range the flight reads the atmosphere in [m]
H_VIRTUAL_FLOOR = _atm_mod.H_MIN + 1.0  # virtual terrain: air below held at this state

# Dormand-Prince 5(4): SciPy RK45's tableau, error weights and dense-output matrix
DP_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
DP_A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
DP_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
DP_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
DP_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 5.0  # -1 / (error estimator order 4 + 1)
EPS = float(np.finfo(float).eps)
ROOT_TOL = 4.0 * EPS  # solve_ivp's event tolerance (brentq xtol = rtol = 4 eps)
ROOT_MAXITER = 100
N_AUX = 6  # recorded per sample: alpha, Mach, dynamic pressure, load factor, heat flux, thrust

# Compile time (a fresh install compiles once; cache=True keeps it): numba compiles every
# function into its own library, links in all it calls and optimises and emits the lot, so
# each level of a deep call tree pays for everything below it. Three kinds: entries (called
# from Python), the physics and small helpers (compiled once each, linked into callers), and
# functions with a single caller (the integrator's loop, the guidance-law pieces), inlined
# into it at numba's IR level. Array assignments are loops (copy_into): numba's array
# assignment compiles its shape-error message formatting. Measured, cold: 12 s CPU, against
# 20 s with every function separate and 30 s with the helpers inlined too (numba's inliner
# copies a helper's IR at every call site).
_entry = njit(cache=True, error_model="numpy")
_jit = njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
_inline = njit(error_model="numpy", inline="always")


def call_compiled(kernel, *args):
    """``kernel(*args)`` for a compiled kernel. A SIGINT or SIGTERM whose Python handler raised
    while the kernel ran comes out of numba's dispatcher as ``SystemError("... returned a
    result with an exception set")`` with the interrupt as its cause: the interrupt itself is
    raised instead, so an interrupted run stops as one (exit 130), not as a failed analysis."""
    try:
        return kernel(*args)
    except SystemError as exc:
        if isinstance(exc.__cause__, KeyboardInterrupt):
            raise exc.__cause__ from None
        raise


# ---------------------------------------------------------------------------- aero table
# Rows are read in place (grid[row, k]): a row view would be a new array, reference-counted
# on every call
@_jit
def grid_cell(grid, row, x):
    """(i, u) of x on the increasing grid ``grid[row]``, clamped at the ends (u in [0, 1])."""
    n = grid.shape[1]
    if x <= grid[row, 0]:
        return 0, 0.0
    if x >= grid[row, n - 1]:
        return n - 2, 1.0
    lo, hi = 0, n  # bisect right
    while lo < hi:
        mid = (lo + hi) // 2
        if x < grid[row, mid]:
            hi = mid
        else:
            lo = mid + 1
    i = min(max(lo - 1, 0), n - 2)  # NaN lands in the last cell
    return i, (x - grid[row, i]) / (grid[row, i + 1] - grid[row, i])


@_jit
def coefficients_at(ctx, M, a):
    """(CL, CD) at Mach M and alpha a [rad], bilinear."""
    i, u = grid_cell(ctx[C_MV], MV_MACH, M)
    j, v = grid_cell(ctx[C_AV], AV_ALPHA, a)
    c = ctx[C_COEF]
    w00, w10, w01, w11 = (1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v
    return (w00 * c[0, i, j] + w10 * c[0, i + 1, j] + w01 * c[0, i, j + 1] + w11 * c[0, i + 1, j + 1],
            w00 * c[1, i, j] + w10 * c[1, i + 1, j] + w01 * c[1, i, j + 1] + w11 * c[1, i + 1, j + 1])


@_jit
def row_value(coef, w, i, u, k):
    """Node k of the alpha row of coefficient w (0 CL, 1 CD) at the Mach cell (i, u)."""
    return coef[w, i, k] + u * (coef[w, i + 1, k] - coef[w, i, k])


@_jit
def mach_value(mv, row, i, u):
    """A per-Mach row (plume relief, alpha of max L/D) at the Mach cell (i, u)."""
    return mv[row, i] + u * (mv[row, i + 1] - mv[row, i])


@_jit
def alpha_max_ld(ctx, M):
    i, u = grid_cell(ctx[C_MV], MV_MACH, M)
    return mach_value(ctx[C_MV], MV_ALPHA_LD, i, u)


@_jit
def row_interp(av, coef, w, i, u, x):
    """The alpha row of coefficient w at Mach cell (i, u), read at alpha x (clamped)."""
    n = av.shape[1]
    if x <= av[AV_ALPHA, 0]:
        return row_value(coef, w, i, u, 0)
    if x >= av[AV_ALPHA, n - 1]:
        return row_value(coef, w, i, u, n - 1)
    k, _ = grid_cell(av, AV_ALPHA, x)
    r0, r1 = row_value(coef, w, i, u, k), row_value(coef, w, i, u, k + 1)
    return r0 + (r1 - r0) * (x - av[AV_ALPHA, k]) / (av[AV_ALPHA, k + 1] - av[AV_ALPHA, k])


# ---------------------------------------------------------------------------- environment
@_jit
def atm_altitude(ctx, h):
    """Altitude at which the air is read: h, or the held floor state in the virtual terrain
    of a return segment; outside the model's range the error is noted in info."""
    if ctx[C_PAR][G_VIRTUAL] != 0.0 and h < H_VIRTUAL_FLOOR:
        return H_VIRTUAL_FLOOR
    if not (H_ATM_LO < h < H_ATM_HI):
        info = ctx[C_PAR]
        if info[I_ERR] == 0.0:
            info[I_ERR], info[I_ERR_H] = ERR_ALTITUDE, h
        return 0.0 if h != h else min(max(h, H_ATM_LO), H_ATM_HI)
    return h


@_jit
def env(ctx, h):
    """(p, rho, a, g) at altitude h; the density times the case's density factor (model
    uncertainty; its d ln rho / dh is unchanged)."""
    _t, p, rho, a, _mu = atmosphere_lookup(atm_altitude(ctx, h), ctx[C_ATM])
    return p, rho * ctx[C_PAR][P_RHO_FACTOR], a, gravity_scalar(h)


@_jit
def dlnrho_dh(ctx, h):
    """d(ln rho)/dh of the air read (0 where the virtual air is held constant)."""
    h_a = atm_altitude(ctx, h)
    return 0.0 if h_a != h else log_density_slope_lookup(h, ctx[C_ATM])


@_jit
def thrust(ctx, p):
    par = ctx[C_PAR]
    return par[P_FVAC] - par[P_KAE] * p if ctx[C_PAR][G_THRUST] != 0.0 else 0.0


# ---------------------------------------------------------------------------- guidance laws
@_inline
def solve_force_balance(ctx, i, u, A, B, C):
    """alpha with A sin(alpha) + B CL(alpha) = C, CL piecewise linear on the alpha grid at the
    Mach cell (i, u): the root of the first bracketing cell, or the nearer grid end when the
    balance cannot be met (gamma then drifts, as it physically would)."""
    av, coef = ctx[C_AV], ctx[C_COEF]
    n = av.shape[1]
    cl_prev = row_value(coef, 0, i, u, 0)
    f_prev = A * av[AV_SIN, 0] + B * cl_prev - C
    if f_prev >= 0.0:
        return av[AV_ALPHA, 0]
    for k in range(1, n):
        cl_k = row_value(coef, 0, i, u, k)
        f = A * av[AV_SIN, k] + B * cl_k - C
        if f >= 0.0:
            a0, a1 = av[AV_ALPHA, k - 1], av[AV_ALPHA, k]
            slope = (cl_k - cl_prev) / (a1 - a0)
            a = a0 + (a1 - a0) * (-f_prev) / (f - f_prev)
            for _ in range(4):  # Newton on the smooth sin term, CL linear in the cell
                r = A * math.sin(a) + B * (cl_prev + slope * (a - a0)) - C
                d = A * math.cos(a) + B * slope
                a -= r / d
            return min(max(a, a0), a1)
        f_prev, cl_prev = f, cl_k
    return av[AV_ALPHA, n - 1]


@_jit
def alpha_gamma_hold(ctx, y, p, rho, a, g):
    """alpha making the right-hand side of Eq. 3.2 zero (dgamma/dt = 0), thesis 3.1.2."""
    par, seg = ctx[C_PAR], ctx[C_PAR]
    V, gam, m = y[IV], y[IG], y[IM]
    q = 0.5 * rho * V * V
    i, u = grid_cell(ctx[C_MV], MV_MACH, V / a)
    C = m * g * math.cos(gam)
    if par[P_CURV] != 0.0:
        C -= m * V * V * math.cos(gam) / (R_EARTH + y[IH])
    cphi = math.cos(seg[G_BANK])
    return solve_force_balance(ctx, i, u, thrust(ctx, p), q * par[P_S], C / cphi)


@_jit
def heat_track_requirement(ctx, y, rho, a, g):
    """Drag coefficient that keeps the heat flux on q_track (Eq. 3.7), thrust off.

    d ln q/dt = N1 (d ln rho/dh) V sin(gamma) + N2 (dV/dt)/V  is set to
    -K ln(q/q_track) (K: feedback gain against integration drift); with
    dV/dt = -D/m - g sin(gamma) this gives the drag, hence C_D, to fly.
    """
    par = ctx[C_PAR]
    V, gam, m, h = y[IV], y[IG], y[IM], y[IH]
    n1, n2 = par[P_N1], par[P_N2]
    qdot = stagnation_heat_flux_scalar(rho, V, par[P_KHEAT], n1, n2)
    slope = dlnrho_dh(ctx, h)
    target = -par[P_HEAT_GAIN] * math.log(max(qdot, 1e-30) / ctx[C_PAR][G_QTRACK])
    vdot_req = (target - n1 * slope * V * math.sin(gam)) * V / n2
    drag_req = m * (-vdot_req - g * math.sin(gam))
    qS = 0.5 * rho * V * V * par[P_S]
    return drag_req / qS


@_inline
def solve_drag(ctx, i, u, cd_req, a_lo, a_hi):
    """alpha in [a_lo, a_hi] with CD(alpha) = cd_req, CD piecewise linear and rising."""
    av, coef = ctx[C_AV], ctx[C_COEF]
    n = av.shape[1]
    found, best = False, 0.0
    for k in range(1, n):
        a0, a1 = av[AV_ALPHA, k - 1], av[AV_ALPHA, k]
        if a1 < a_lo or a0 > a_hi:
            continue
        c0, c1 = row_value(coef, 1, i, u, k - 1), row_value(coef, 1, i, u, k)
        if (c0 - cd_req) * (c1 - cd_req) <= 0.0 and c1 != c0:
            found, best = True, a0 + (a1 - a0) * (cd_req - c0) / (c1 - c0)
            break
    if not found:  # requirement outside the reachable drag range: saturate
        high = av[AV_ALPHA, n - 1] <= a_hi
        best = a_hi if (not high or cd_req > row_value(coef, 1, i, u, n - 1)) else a_lo
        if cd_req <= row_value(coef, 1, i, u, 0):
            best = a_lo
    return min(max(best, a_lo), a_hi)


@_inline
def alpha_heat_track(ctx, y, rho, a, g):
    """Drag-modulating alpha between alpha of max L/D and alpha_max on the heat flux."""
    M = y[IV] / a
    cd_req = heat_track_requirement(ctx, y, rho, a, g)
    i, u = grid_cell(ctx[C_MV], MV_MACH, M)
    a_lo = mach_value(ctx[C_MV], MV_ALPHA_LD, i, u)
    return solve_drag(ctx, i, u, cd_req, a_lo, ctx[C_PAR][P_AMAX_REENTRY])


@_inline
def alpha_law(ctx, y, p, rho, a, g):
    """Angle of attack [rad] of the current segment's guidance law."""
    seg = ctx[C_PAR]
    mode = seg[G_MODE]
    if mode == MODE_FIXED:
        return seg[G_ALPHA]
    if mode == MODE_MAX_LD:
        return alpha_max_ld(ctx, y[IV] / a)
    if mode == MODE_CLIMB:
        # ascent: alpha of max L/D (plus the case's pull-up increment), floored by the
        # gamma-hold alpha so that the path never curves down (at low speed the max-L/D
        # lift is below the weight)
        return max(alpha_max_ld(ctx, y[IV] / a) + ctx[C_PAR][P_PULLUP],
                   alpha_gamma_hold(ctx, y, p, rho, a, g))
    if mode == MODE_HOLD:
        return alpha_gamma_hold(ctx, y, p, rho, a, g)
    return alpha_heat_track(ctx, y, rho, a, g)


@_jit
def load_factor_at(ctx, k_n, M, alpha):
    cl, cd = coefficients_at(ctx, M, alpha)
    return k_n * (cl * math.cos(alpha) + cd * math.sin(alpha))


@_inline
def alpha_load_limit(ctx, y, rho, a, alpha_law_):
    """Largest alpha <= ``alpha_law_`` whose load factor (L cos a + D sin a)/(m g0) is at
    most the segment's cap (the table's alpha nodes, linear between them)."""
    n_cap = ctx[C_PAR][G_NCAP]
    V, m = y[IV], y[IM]
    M = V / a
    k_n = 0.5 * rho * V * V * ctx[C_PAR][P_S] / (m * G0)
    if load_factor_at(ctx, k_n, M, alpha_law_) <= n_cap:
        return alpha_law_
    # the load grows with alpha from 0 up: the crossing on the table's nodes below the law
    a_prev = 0.0
    n_prev = load_factor_at(ctx, k_n, M, a_prev)
    if n_prev > n_cap:
        return 0.0  # even zero alpha pulls more: fly it (the least load available)
    av = ctx[C_AV]
    n = av.shape[1]
    for k in range(n + 1):
        a_next = av[AV_ALPHA, k] if k < n else alpha_law_
        if k < n and not (0.0 < a_next < alpha_law_):
            continue
        n_next = load_factor_at(ctx, k_n, M, a_next)
        if n_next > n_cap:
            return a_prev + (n_cap - n_prev) / (n_next - n_prev) * (a_next - a_prev)
        a_prev, n_prev = a_next, n_next
    return alpha_law_


@_inline
def alpha_flown(ctx, y, p, rho, a, g):
    """The law's alpha, lowered to the segment's load-factor limit when it has one."""
    alpha = alpha_law(ctx, y, p, rho, a, g)
    if ctx[C_PAR][G_NCAP] > 0.0:
        alpha = min(alpha, alpha_load_limit(ctx, y, rho, a, alpha))
    return alpha


# ---------------------------------------------------------------------------- right-hand side
@_jit
def forces(ctx, y):
    """(p, rho, a, g, alpha, M, L, D, T) of the state y under the segment's guidance."""
    p, rho, a, g = env(ctx, y[IH])
    alpha = alpha_flown(ctx, y, p, rho, a, g)
    V = y[IV]
    M = V / a
    cl, cd = coefficients_at(ctx, M, alpha)
    if ctx[C_PAR][G_THRUST] != 0.0:  # the power-on rule: the plume fills the exits' base share
        i, u = grid_cell(ctx[C_MV], MV_MACH, M)
        cd -= mach_value(ctx[C_MV], MV_RELIEF, i, u)
    qS = 0.5 * rho * V * V * ctx[C_PAR][P_S]
    return p, rho, a, g, alpha, M, cl * qS, cd * qS, thrust(ctx, p)


@_jit
def rhs(ctx, t, y, dy):
    """dy/dt of Eq. 3.1-3.5 (3.9-3.11 when banked), the ground run and the loss integrals
    Eq. 3.16-3.19, written into dy."""
    par, seg = ctx[C_PAR], ctx[C_PAR]
    ctx[C_PAR][I_NRHS] += 1.0
    p, rho, a, g, alpha, M, L, D, T = forces(ctx, y)
    V, gam, m, psi, bank = y[IV], y[IG], y[IM], y[IPSI], seg[G_BANK]
    dy[:] = 0.0
    cg, sg = math.cos(gam), math.sin(gam)
    if seg[G_GROUND] != 0.0:
        normal = m * g - L - T * math.sin(alpha)
        fric = seg[G_FRICTION] * normal if normal > 0.0 else 0.0
        dy[IV] = (T * math.cos(alpha) - D - fric) / m
        dy[ILF] = fric / m
    else:
        dy[IV] = (T * math.cos(alpha) - D) / m - g * sg
        lift_total = T * math.sin(alpha) + L
        dgam = (lift_total * math.cos(bank) / m - g * cg) / V
        if par[P_CURV] != 0.0:
            dgam += V * cg / (R_EARTH + y[IH])
        dy[IG] = dgam
        dy[IH] = V * sg
        if bank != 0.0 and bank != math.pi:
            dy[IPSI] = lift_total * math.sin(bank) / (m * V * cg)  # Eq. 3.10-3.11
    dy[IX] = V * cg * math.cos(psi)
    dy[IY] = V * cg * math.sin(psi)
    if T > 0.0:
        dy[IM] = -par[P_MDOT]
        if seg[G_GROUND] == 0.0:
            dy[ILG], dy[ILA], dy[ILS], dy[ILP] = loss_rates(g, gam, par[P_FVAC], T, alpha, m, D)
        else:
            dy[ILA] = D / m
            dy[ILS] = T * (1.0 - math.cos(alpha)) / m
            dy[ILP] = (par[P_FVAC] - T) / m


@_inline
def sample_aux(ctx, y, out):
    """The recorded quantities of one sample: alpha, Mach, dynamic pressure, load factor,
    heat flux, thrust."""
    par = ctx[C_PAR]
    p, rho, a, g, alpha, M, L, D, T = forces(ctx, y)
    out[0], out[1], out[2] = alpha, M, 0.5 * rho * y[IV] ** 2
    out[3] = (L * math.cos(alpha) + D * math.sin(alpha)) / (y[IM] * G0)
    out[4] = stagnation_heat_flux_scalar(rho, y[IV], par[P_KHEAT], par[P_N1], par[P_N2])
    out[5] = T


# ---------------------------------------------------------------------------- events
@_jit
def event_at(ctx, kind, index, value, t, y):
    """Value of one event function at (t, y); its zero is the event."""
    par = ctx[C_PAR]
    if kind == EV_STATE:
        return y[index] - value
    if kind == EV_TIME:
        return t - value
    if kind == EV_OFF_FLOOR:  # the climb law leaves its gamma-hold floor
        p, rho, a, g = env(ctx, y[IH])
        return (alpha_max_ld(ctx, y[IV] / a) + par[P_PULLUP]
                - alpha_gamma_hold(ctx, y, p, rho, a, g))
    if kind == EV_DLNQ:  # d ln(q_heat)/dt, zero at the heat-flux peak
        p, rho, a, g, alpha, M, L, D, T = forces(ctx, y)
        vdot = -D / y[IM] - g * math.sin(y[IG])
        return (par[P_N1] * dlnrho_dh(ctx, y[IH]) * y[IV] * math.sin(y[IG])
                + par[P_N2] * vdot / y[IV])
    if kind == EV_HEAT:
        _p, rho, _a, _g = env(ctx, y[IH])
        return stagnation_heat_flux_scalar(rho, y[IV], par[P_KHEAT], par[P_N1],
                                           par[P_N2]) - value
    if kind == EV_TRACK_END:  # the drag the heat flux asks for falls to that of max L/D
        p, rho, a, g = env(ctx, y[IH])
        i, u = grid_cell(ctx[C_MV], MV_MACH, y[IV] / a)
        a_lo = mach_value(ctx[C_MV], MV_ALPHA_LD, i, u)
        cd_lo = row_interp(ctx[C_AV], ctx[C_COEF], 1, i, u, a_lo)
        return heat_track_requirement(ctx, y, rho, a, g) - cd_lo
    _p, _rho, a, _g = env(ctx, y[IH])  # EV_MACH
    return y[IV] / a - value


@_jit
def events_at(ctx, ev, t, y, out):
    kinds, index, values = ev[0], ev[1], ev[2]
    for k in range(kinds.size):
        out[k] = event_at(ctx, kinds[k], index[k], values[k], t, y)


# ---------------------------------------------------------------------------- integrator
@_jit
def scaled_rms(x, scale):
    """RMS norm of x / scale (SciPy's ``norm``)."""
    acc = 0.0
    for j in range(N_STATE):
        r = x[j] / scale[j]
        acc += r * r
    return math.sqrt(acc) / math.sqrt(N_STATE)


@_jit
def initial_step(ctx, t0, y0, f0, t_bound, rtol, atol, work):
    """SciPy's select_initial_step (Hairer, Norsett & Wanner II.4), error order 4."""
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    scale, y1, f1 = work[0], work[1], work[2]
    for j in range(N_STATE):
        scale[j] = atol[j] + abs(y0[j]) * rtol
    d0, d1 = scaled_rms(y0, scale), scaled_rms(f0, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    for j in range(N_STATE):
        y1[j] = y0[j] + h0 * f0[j]
    rhs(ctx, t0 + h0, y1, f1)
    for j in range(N_STATE):
        f1[j] = f1[j] - f0[j]
    d2 = scaled_rms(f1, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100.0 * h0, h1, interval)


@_jit
def dp_step(ctx, t, y, f, h, K, y_new, work):
    """One Dormand-Prince step of size h: stages in K (row 6 = f(t + h, y_new)), y_new."""
    ys = work[0]
    copy_into(K[0], f)
    for s in range(1, 6):
        for j in range(N_STATE):
            acc = 0.0
            for r in range(s):
                acc += K[r, j] * DP_A[s, r]
            ys[j] = y[j] + acc * h
        rhs(ctx, t + DP_C[s] * h, ys, K[s])
    for j in range(N_STATE):
        acc = 0.0
        for r in range(6):
            acc += K[r, j] * DP_B[r]
        y_new[j] = y[j] + h * acc
    rhs(ctx, t + h, y_new, K[6])


@_jit
def error_norm(K, h, y, y_new, rtol, atol):
    """SciPy's error norm: RMS of h K^T E over atol + rtol max(|y|, |y_new|)."""
    acc = 0.0
    for j in range(N_STATE):
        err = 0.0
        for r in range(7):
            err += K[r, j] * DP_E[r]
        q = err * h / (atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol)
        acc += q * q
    return math.sqrt(acc) / math.sqrt(N_STATE)


@_inline
def advance(ctx, t, y, f, h_abs, t_bound, rtol, atol, K, y_new, work):
    """One accepted step from (t, y) as SciPy's RK45 takes it. Returns (status, t_new,
    h_abs of the next step); the new state is in y_new and its derivative in K[6]."""
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    h_abs = min(max(h_abs, min_step), np.inf)
    rejected = False
    while True:
        if h_abs < min_step:
            return ST_STEP_TOO_SMALL, t, h_abs
        t_new = t + h_abs
        if t_new - t_bound > 0.0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        dp_step(ctx, t, y, f, h, K, y_new, work)
        if ctx[C_PAR][I_ERR] != 0.0:
            return ST_ALTITUDE, t, h_abs
        e = error_norm(K, h, y, y_new, rtol, atol)
        if e < 1.0:
            factor = MAX_FACTOR if e == 0.0 else min(MAX_FACTOR, SAFETY * e ** ERROR_EXPONENT)
            if rejected:
                factor = min(1.0, factor)
            return ST_CAP, t_new, h_abs * factor
        h_abs *= max(MIN_FACTOR, SAFETY * e ** ERROR_EXPONENT)
        rejected = True


@_jit
def dense_matrix(K, Q):
    """Q = K^T P: the quartic interpolant's coefficients of the last step."""
    for j in range(N_STATE):
        for c in range(4):
            acc = 0.0
            for r in range(7):
                acc += K[r, j] * DP_P[r, c]
            Q[j, c] = acc


@_jit
def dense_value(t_old, h, y_old, Q, t, out):
    """The dense output y(t) inside the last step."""
    x = (t - t_old) / h
    p1 = x
    p2 = p1 * x
    p3 = p2 * x
    p4 = p3 * x
    for j in range(N_STATE):
        out[j] = h * (Q[j, 0] * p1 + Q[j, 1] * p2 + Q[j, 2] * p3 + Q[j, 3] * p4) + y_old[j]


@_jit
def event_on_step(ctx, ev, k, step, t, ybuf):
    """Event k at time t inside the step (t_old, h, y_old, Q) on its dense output."""
    dense_value(step[0], step[1], step[2], step[3], t, ybuf)
    return event_at(ctx, ev[0][k], ev[1][k], ev[2][k], t, ybuf)


@_jit
def brent_root(ctx, ev, k, step, ybuf, a, b):
    """Zero of event k on the step's dense output in [a, b] by Brent's method (inverse
    quadratic / secant steps guarded by bisection), to SciPy's event tolerance: xtol = rtol =
    4 eps, 100 iterations. Returns (root, status)."""
    fa = event_on_step(ctx, ev, k, step, a, ybuf)
    fb = event_on_step(ctx, ev, k, step, b, ybuf)
    if fa * fb > 0.0:
        return b, ST_ROOT_SIGN
    if fa == 0.0:
        return a, ST_CAP
    if fb == 0.0:
        return b, ST_CAP
    # b: best estimate, a: previous one, c: the bracket's other end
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
            return b, ST_CAP
        d, e = brent_step(a, b, c, fa, fb, fc, d, e, half, tol)
        a, fa = b, fb
        b += e if abs(e) > tol else (tol if half > 0.0 else -tol)
        fb = event_on_step(ctx, ev, k, step, b, ybuf)
    return b, ST_ROOT_CONV


@_jit
def brent_step(a, b, c, fa, fb, fc, d, e, half, tol):
    """(previous step, this step) of Brent's method: interpolation when it is short and
    the function is falling, else bisection."""
    if abs(d) > tol and abs(fb) < abs(fa):
        if a == c:  # secant
            s = -fb * (b - a) / (fb - fa)
        else:  # inverse quadratic
            da = (fa - fb) / (a - b)
            dc = (fc - fb) / (c - b)
            s = -fb * (fc * dc - fa * da) / (dc * da * (fc - fa))
        if 2.0 * abs(s) < min(abs(d), 3.0 * abs(half) - tol):
            return e, s
    return half, half


@_inline
def locate_events(ctx, ev, g, g_new, step, K, ybuf, hit):
    """Events whose sign changed over the step, in SciPy's order: every root found; at a
    terminal one, the earliest terminal root ends the segment. ``hit`` gets (terminal event
    index or -1, its time, watch event index or -1, its time, the state there); returns the
    status. The step's interpolant (step[3]) is made from K at the first sign change."""
    direction, terminal = ev[3], ev[4]
    n = g.size
    roots = np.full(n, np.inf)
    any_terminal, dense = False, False
    for k in range(n):
        up = g[k] <= 0.0 and g_new[k] >= 0.0
        down = g[k] >= 0.0 and g_new[k] <= 0.0
        if (up and direction[k] > 0) or (down and direction[k] < 0) or (
                (up or down) and direction[k] == 0):
            if not dense:
                dense_matrix(K, step[3])
                dense = True
            root, status = brent_root(ctx, ev, k, step, ybuf, step[0], step[0] + step[1])
            if status != ST_CAP:
                return status
            roots[k] = root
            any_terminal = any_terminal or terminal[k] != 0.0
    t_end = np.inf
    if any_terminal:
        for k in range(n):
            if terminal[k] != 0.0 and roots[k] < t_end:
                t_end = roots[k]
                hit[0], hit[1] = k, t_end
    for k in range(n):
        if terminal[k] == 0.0 and roots[k] < np.inf and roots[k] <= t_end and hit[2] < 0.0:
            hit[2], hit[3] = k, roots[k]
            dense_value(step[0], step[1], step[2], step[3], roots[k], hit[4:])
    return ST_CAP


@_jit
def copy_into(dst, src):
    """dst[:] = src by a loop (an array assignment compiles numba's shape-error formatting)."""
    for j in range(src.size):
        dst[j] = src[j]


@_jit
def grow(ts, ys, n):
    """The sample buffers, doubled when full."""
    if n < ts.size:
        return ts, ys
    ts2 = np.empty(2 * ts.size)
    ys2 = np.empty((2 * ts.size, N_STATE))
    for i in range(n):
        ts2[i] = ts[i]
        copy_into(ys2[i], ys[i])
    return ts2, ys2


@_inline
def integrate(ctx, t0, y0, t_bound, rtol, atol, ev):
    """Fly from (t0, y0) to the first terminal event or t_bound.

    Returns (status, n, ts, ys, hit): the samples (SciPy's accepted steps; the last one at
    the terminal event) and ``hit`` = (terminal event or -1, time, watch event or -1, time,
    the N_STATE values of the state at the watch event).
    """
    ctx[C_PAR][I_ERR] = 0.0
    hit = np.full(4 + N_STATE, np.nan)
    hit[0] = hit[2] = -1.0
    ts, ys = np.empty(256), np.empty((256, N_STATE))
    ts[0], n = t0, 1
    copy_into(ys[0], y0)
    K, y, y_new, y_old = np.empty((7, N_STATE)), y0.copy(), np.empty(N_STATE), np.empty(N_STATE)
    f, work, ybuf = np.empty(N_STATE), np.empty((3, N_STATE)), np.empty(N_STATE)
    g, g_new, Q = np.empty(ev[0].size), np.empty(ev[0].size), np.empty((N_STATE, 4))
    rhs(ctx, t0, y, f)
    h_abs = initial_step(ctx, t0, y, f, t_bound, rtol, atol, work)
    events_at(ctx, ev, t0, y, g)
    t = t0
    while ctx[C_PAR][I_ERR] == 0.0:
        status, t_new, h_abs = advance(ctx, t, y, f, h_abs, t_bound, rtol, atol, K, y_new, work)
        if status != ST_CAP:
            return status, n, ts, ys, hit
        events_at(ctx, ev, t_new, y_new, g_new)
        if ctx[C_PAR][I_ERR] != 0.0:
            break
        copy_into(y_old, y)
        step = (t, t_new - t, y_old, Q)
        status = locate_events(ctx, ev, g, g_new, step, K, ybuf, hit)
        if status != ST_CAP:
            return status, n, ts, ys, hit
        copy_into(y, y_new)
        copy_into(f, K[6])
        copy_into(g, g_new)
        t = t_new
        ts, ys = grow(ts, ys, n)
        if hit[0] >= 0.0:
            t = hit[1]
            dense_value(step[0], step[1], step[2], Q, t, y)
        ts[n] = t
        copy_into(ys[n], y)
        n += 1
        if hit[0] >= 0.0:
            return ST_EVENT, n, ts, ys, hit
        if t - t_bound >= 0.0:
            return ST_CAP, n, ts, ys, hit
    return ST_ALTITUDE, n, ts, ys, hit


@_jit
def record_samples(ctx, ts, ys, n):
    """Recorded quantities (N_AUX columns, see sample_aux) at the first n samples."""
    aux = np.empty((n, N_AUX))
    for i in range(n):
        sample_aux(ctx, ys[i], aux[i])
    return aux


def _dependency_digest() -> str:
    """Digest of the sources compiled into the flight from other modules (see the module
    docstring: numba's cache does not see them change)."""
    h = hashlib.sha256()
    for mod in (_atm_mod, _grav_mod, _heat_mod, _loss_mod):
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()


def _make_entries(digest: str):
    """The functions called from Python, each a closure over ``digest`` (the cache key of
    the module docstring); everything they call is compiled into their cached code."""
    @_entry
    def fly_segment(ctx, t0, y0, t_bound, rtol, atol, ev):
        """One segment: ``integrate`` plus the recorded quantities of its samples.
        Returns (status, ts, ys, aux, hit) with arrays trimmed to the samples."""
        _ = digest
        status, n, ts, ys, hit = integrate(ctx, t0, y0, t_bound, rtol, atol, ev)
        aux = record_samples(ctx, ts, ys, n) if status == ST_EVENT else np.empty((0, N_AUX))
        return status, ts[:n].copy(), ys[:n].copy(), aux, hit

    @_entry
    def event_value(ctx, kind, index, value, t, y):
        """Value of one event function at (t, y); its zero is the event."""
        _ = digest
        return event_at(ctx, kind, index, value, t, y)

    @_entry
    def aero_coefficients(ctx, M, a):
        """(CL, CD) at Mach M and alpha a [rad], bilinear."""
        _ = digest
        return coefficients_at(ctx, M, a)

    @_entry
    def record(ctx, ts, ys, n):
        """Recorded quantities (N_AUX columns, see sample_aux) at the first n samples."""
        _ = digest
        return record_samples(ctx, ts, ys, n)

    @_entry
    def rhs_value(ctx, t, y):
        """dy/dt as a new array (SciPy's reference path)."""
        _ = digest
        dy = np.empty(N_STATE)
        rhs(ctx, t, y, dy)
        return dy

    return fly_segment, event_value, aero_coefficients, record, rhs_value


fly_segment, event_value, aero_coefficients, record, rhs_value = _make_entries(_dependency_digest())
