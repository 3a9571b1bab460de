"""Upper-stage guidance "optimal": a linear-tangent pitch law solved per staging state (thesis 6.2).

The thesis flies hand-set angle-of-attack steps and recommends (section 6.2, "Upper stage
trajectory design") optimising the profile "to ensure an upper stage trajectory with
minimum gravity and steering losses". Here the upper stage finds its own burn-1 steering
on every flight.

Law: linear tangent in pitch,

    tan(psi(t)) = tan(psi_0) + (tan(psi_1) - tan(psi_0)) t / T_PITCH,
    alpha = psi - gamma + (theta - theta_0)

psi is the thrust direction above the local horizontal *at staging* (a fixed inertial
direction in the orbit plane; theta - theta_0 turns the local horizontal of the moment
into it), t the time since staging; the parameters are the pitch at staging psi_0 and
T_PITCH = 300 s later psi_1. Why this law: for thrust in vacuum over a flat Earth in
uniform gravity, the thrust direction of a minimum-propellant (or minimum-time) ascent
satisfies exactly tan(psi) = (a + b t) / (c + d t); with the downrange free the bilinear
form reduces to the linear tangent (Bryson & Ho, Applied Optimal Control, sec. 2.7), the
law of the Saturn IGM and the Shuttle's PEG. Burn 1 here lasts 5-9 min and crosses a few
degrees of range angle, so the flat-Earth optimum is a close approximation; two smooth
parameters trade gravity loss (staging near 80 deg with thrust/weight ~0.6) against
steering loss and the coast floor, and a smooth law keeps the solved propellant smooth in
the staging state. The thesis's alpha steps with free angles and durations were not
taken: every switch is a kink of the steering, the number of steps is one more choice,
and a duration that shrinks to zero changes the problem's structure. The steps stay
available as guidance = "steps". (psi_0, psi_1) rather than (psi_0, pitch rate): the
effects of those two on the flight nearly coincide (their Hessian is near singular), and
the finite-difference errors of the inner solve were amplified by it.

Burn 1 ends at "osculating apogee = target", the coast and the circularising burn 2 are
those of :func:`tsto_mdo.trajectory.upper_stage_flight.fly_from_state`, the same code path as the
steps.

Inner problem, per staging state: maximise the propellant remaining over (psi_0, psi_1)
subject to coast-floor margin >= 0 (lowest altitude of the coast minus
``coast_floor_altitude``, the same quantity as ``min_altitude`` of the steps mode). While
it searches, trial flights are flown on below the floor and, if need be, through the
ground on the Kepler arc (``floor_is_error = False``), so that the margin is smooth and
negative instead of an error; only the converged flight is reported. The floor binds at
every optimum seen (the least-propellant flight cuts off slightly descending and coasts
through a perigee on the floor, a Hohmann-like transfer from as low as allowed), and its
multiplier is small (~0.2 kg per 10 km).

Solver. Cold: the best point of a small grid, scipy's SLSQP for a few iterations (robust
far from the optimum; it creeps near it), then Newton. Newton: an SQP on the KKT
conditions with Hessians of the objective and of the floor margin fitted on a 9-point
stencil, gradients by central differences (step 1e-3 rad: unbiased to O(step^2), so the
solved law is stationary, which the envelope-theorem sensitivities of
upper_stage_sensitivity.py rely on). Warm: Newton from the previous solution with its
Hessians (a nearby staging state, as an outer optimizer step makes): 3-5 iterations of 5
flights (~20 flights; ~100 cold). scipy's SLSQP restarts its quasi-Newton Hessian from
the identity on every call, so warm-started it needed ~40 flights per solve; hence the
small Newton here. Converged when a step's predicted gain is below 1e-8 kg, the step
along the floor (or the whole step, floor free) below 2e-11 rad and the floor met within
1 m; then the floor is polished along its normal to 1e-6 m.

Unreachable orbit: the propellant remaining of the best flight is negative (virtual
propellant, see upper_stage_flight.py), ``reached`` False, smooth in the staging state, so an
outer optimizer sees a gradient back toward feasibility. The floor can practically always
be kept (a steeper climb cuts off higher, virtual propellant pays for it); if no law flown
keeps it, the law of the largest margin found is reported with ``reached`` False and the
negative margin (that maximum is not smooth: it sits on the kink of the lowest coast
altitude at a level cut-off). A floor at or above the target orbit is degenerate input
(AnalysisError).

A pure function of the staging state: a flight is smooth to ~1e-11 kg in the parameters
(rtol 1e-10), so the law converges to ~2e-11 rad from any start, and a warm start changes
the flights flown, not the answer. Measured (tests/test_upper_stage_guidance.py): two
designs solved in both orders, cold and warm, agree to <= 3e-11 relative in every output
(the margin on the floor to 1e-6 m). Outer derivatives need no re-solve: see
:mod:`tsto_mdo.trajectory.upper_stage_sensitivity`.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from openmdao.api import AnalysisError
from scipy.optimize import minimize

from .upper_stage_equations import T_PITCH, linear_tangent_alpha, linear_tangent_pitch  # noqa: F401  (T_PITCH re-exported)

# T_PITCH: time of the second pitch parameter [s], ~2/3 of a typical burn 1 (the law's
# equations are upper_stage_equations', compiled into the flight)
OBJ_SCALE = 100.0  # propellant [kg] per unit of the scaled objective f
MARGIN_SCALE = 1.0e4  # coast-floor margin [m] per unit of the scaled constraint c
GRAD_STEP = 1.0e-4  # forward-difference step in the parameters [rad] of SLSQP's gradients
# Newton's gradients: central differences of this step [rad] (= HESS_STEP: the Hessian
# stencil holds their points). Unbiased to O(step^2) (~1e-6 of the scaled gradient), so
# the solved law is stationary to that, which the envelope-theorem sensitivities
# (upper_stage_sensitivity.py) rely on; a forward difference's O(step) bias left the
# solved law ~5e-5 rad off the optimum. Noise: the flights are smooth to ~1e-13 of f
# (1e-11 kg), so the gradient to ~5e-11 and the law to ~1e-11 rad.
NEWTON_GRAD_STEP = 1.0e-3
# converged also needs the Newton step along the floor (or the whole step, floor free)
# below this [rad]: the law, and every output that moves with it, is then the same to
# ~1e-9 relative from any start (a warm start changes the flights flown, not the answer)
PARAM_TOL = 2.0e-11
HESS_STEP = 1.0e-3  # step of the 6-point quadratic fit giving the Hessians
MODEL_TOL = 1.0e-10  # converged when a step's predicted gain is below this (scaled: 1e-8 kg)
MODEL_TOL_STEP = 1.0e-8  # ... or after a full step predicted to gain below this
C_TOL = 1.0e-6  # a floor met within this (scaled: 1 cm) counts as kept
C_TOL_POLISHABLE = 1.0e-4  # converged if an active floor is met within this (1 m), then ...
C_POLISH = 1.0e-10  # then the floor is met to this (scaled: 1 micrometre)
MAX_STEP = 0.2  # trust radius of one Newton step (scaled parameters)
MAX_ITER = 40
SLSQP_FTOL = 1.0e-6  # cold start: SLSQP to here (scaled: 1e-4 kg) ...
SLSQP_ITER = 15  # ... or this many iterations (it gets near fast, then creeps), then Newton
FRESH_HESSIAN = 1.0e-3  # steps longer than this refit the Hessians (far from the optimum)
# bounds of (psi(0), psi(T_PITCH)) [rad]
LOWER = np.radians([-30.0, -85.0])
UPPER = np.radians([89.0, 85.0])
# cold start: the best of this grid [deg] (feasible first, then the most propellant left)
COLD_PITCH0_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0)
COLD_PITCH1_DEG = (-10.0, 5.0, 20.0, 35.0)


@dataclass(frozen=True)
class LinearTangentSteering:
    """alpha(t, y) of the linear-tangent pitch law (module docstring); a steering law of
    :func:`~tsto_mdo.trajectory.upper_stage_flight.fly_from_state`. Parameters: the pitch at
    staging and T_PITCH seconds later (tan(psi) linear in t through both): far less
    correlated than (psi_0, pitch rate), whose effects on the flight nearly coincide."""
    pitch0: float  # psi(0), thrust direction above the staging local horizontal [rad]
    pitch1: float  # psi(T_PITCH) [rad]
    range_angle0: float  # theta at staging [rad]

    def pitch(self, t: float) -> float:
        return linear_tangent_pitch(t, self.pitch0, self.pitch1)

    def __call__(self, t: float, y) -> float:
        # y = [r, theta, V, gamma, m, ...] of the flight integrator
        return linear_tangent_alpha(t, y[1], y[3], self.pitch0, self.pitch1, self.range_angle0)


@dataclass(frozen=True)
class WarmStart:
    """What a solve hands to the next one (at a nearby staging state)."""
    parameters: tuple[float, float]  # (psi(0), psi(T_PITCH)) [rad]
    hessians: tuple | None = None  # (H_f, H_c), 2x2 nested tuples, scaled units
    multiplier: float = 0.0  # lambda of the floor constraint
    max_margin: bool = False  # True: the floor could not be kept, the margin was maximised


@dataclass(frozen=True)
class GuidanceSolution:
    warm_start: WarmStart  # the solution, to warm-start the next solve
    result: object  # UpperStageResult of the converged flight (no history)
    flights: int  # flights flown by the solve
    iterations: int  # Newton iterations
    feasible: bool  # coast-floor margin >= 0 at the solution
    converged: bool

    @property
    def parameters(self) -> tuple[float, float]:
        return self.warm_start.parameters


class _Model:
    """Cached flights of trial laws: scaled objective f = -remaining, constraint c = margin."""

    def __init__(self, fly, range_angle0):
        self.fly, self.range_angle0, self.cache = fly, range_angle0, {}

    def flight(self, x):
        key = (float(x[0]), float(x[1]))
        if key not in self.cache:
            try:
                self.cache[key] = self.fly(LinearTangentSteering(key[0], key[1], self.range_angle0))
            except AnalysisError as exc:
                self.cache[key] = exc
        return self.cache[key]

    def flown(self):
        """[(x, (f, c))] of the laws flown so far that could be flown."""
        return [(np.array(k), self.values(k)) for k, r in self.cache.items()
                if not isinstance(r, AnalysisError)]

    def values(self, x):
        """(f, c), or None for a law that cannot be flown."""
        r = self.flight(x)
        if isinstance(r, AnalysisError):
            return None
        return np.array([-r.propellant_remaining / OBJ_SCALE, r.coast_floor_margin / MARGIN_SCALE])

    def gradients(self, x, v0, central=False):
        """Forward differences of step GRAD_STEP, or central ones of NEWTON_GRAD_STEP
        (2 x 2: row 0 = grad f, row 1 = grad c); None if a point fails."""
        g = np.zeros((2, 2))
        for i in range(2):
            if central and LOWER[i] <= x[i] - NEWTON_GRAD_STEP and x[i] + NEWTON_GRAD_STEP <= UPPER[i]:
                e = NEWTON_GRAD_STEP * np.eye(2)[i]
                vp, vm = self.values(np.asarray(x) + e), self.values(np.asarray(x) - e)
                if vp is None or vm is None:
                    return None
                g[:, i] = (vp - vm) / (2 * NEWTON_GRAD_STEP)
                continue
            xp = np.array(x, dtype=float)
            h = GRAD_STEP if xp[i] + GRAD_STEP <= UPPER[i] else -GRAD_STEP
            xp[i] += h
            v = self.values(xp)
            if v is None:
                return None
            g[:, i] = (v - v0) / h
        return g

    def hessians(self, x, v0):
        """H_f, H_c from the 9-point central stencil of step HESS_STEP (O(h^2) exact: the
        cross term matters, the two parameters are strongly correlated)."""
        h = HESS_STEP
        pts = {}
        for d in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
            v = self.values(np.asarray(x) + h * np.array(d, dtype=float))
            if v is None:
                return None
            pts[d] = v
        h11 = (pts[1, 0] - 2 * v0 + pts[-1, 0]) / h ** 2
        h22 = (pts[0, 1] - 2 * v0 + pts[0, -1]) / h ** 2
        h12 = (pts[1, 1] - pts[1, -1] - pts[-1, 1] + pts[-1, -1]) / (4 * h ** 2)
        return [np.array([[h11[k], h12[k]], [h12[k], h22[k]]]) for k in range(2)]


def solve_linear_tangent(fly: Callable, range_angle0: float,
                         warm_start: WarmStart | Sequence[float] | None = None) -> GuidanceSolution:
    """Least-propellant (psi(0), psi(T_PITCH)) for one staging state (module docstring).

    ``fly(law)`` flies burn 1 with ``law`` (a :class:`LinearTangentSteering`), coast and
    burn 2, the floor not an error, and returns the UpperStageResult; it may raise
    AnalysisError for a trial law (a point the solve backs off from). ``warm_start``: the
    previous solution's :class:`WarmStart`, or just (psi(0), psi(T_PITCH)).
    """
    model = _Model(fly, range_angle0)
    if warm_start is not None and not isinstance(warm_start, WarmStart):
        warm_start = WarmStart(parameters=tuple(float(v) for v in warm_start))
    sol = None
    if warm_start is not None and warm_start.hessians is not None:
        x0 = _start(model, warm_start)
        if x0 is not None:
            sol = _newton(model, x0, warm_start, max_margin=warm_start.max_margin)
            if not sol.converged:
                sol = None  # the warm start was too far off: start cold
            elif warm_start.max_margin and sol.result.coast_floor_margin > 0.0:
                sol = None  # the floor can be kept again: least propellant, cold
    if sol is None:
        sol = _cold(model, warm_start)
    return dataclasses.replace(sol, flights=len(model.cache))


def _cold(model, warm_start) -> GuidanceSolution:
    """Grid (or the given parameters) -> SLSQP -> Newton; if that does not end converged
    on a feasible law, Newton again from the best feasible law flown so far; if no law
    flown kept the floor, the largest margin."""
    x0 = _start(model, warm_start)
    if x0 is None:
        raise AnalysisError("upper stage guidance: no linear-tangent law of the start grid can be "
                            "flown from this staging state (every trial failed)")
    sol = _newton(model, _slsqp(model, x0), None, max_margin=False)
    if sol.converged and sol.feasible:
        return sol
    feasible = [(-v[0], x) for x, v in model.flown() if v[1] >= 0.0]
    if feasible:
        x_best = max(feasible, key=lambda t: t[0])[1]
        again = _newton(model, x_best, None, max_margin=False, iterations=sol.iterations)
        if again.feasible and (not sol.feasible or (again.converged and not sol.converged) or
                               again.result.propellant_remaining > sol.result.propellant_remaining):
            sol = again
        return sol
    # the floor cannot be kept: the largest margin (its maximum may sit on the kink of the
    # lowest coast altitude at a level cut-off, where Newton stalls: keep the best flown)
    x_best = max(model.flown(), key=lambda t: t[1][1])[0]
    sol = _newton(model, x_best, None, max_margin=True, iterations=sol.iterations)
    x_best = max(model.flown(), key=lambda t: t[1][1])[0]
    if model.values(x_best)[1] > sol.result.coast_floor_margin / MARGIN_SCALE:
        sol = dataclasses.replace(sol, result=model.flight(x_best), converged=False,
                                  warm_start=dataclasses.replace(sol.warm_start, parameters=tuple(x_best)))
    return sol


def _slsqp(model, x0):
    """Cold start: scipy's SLSQP to SLSQP_FTOL from the grid point (robust far from the
    optimum, where the Newton model is poor); a law that cannot be flown stops it there."""
    last = {"x": np.array(x0, dtype=float)}

    class _Stop(Exception):
        pass

    def vals(x):
        v = model.values(x)
        if v is None:
            raise _Stop()
        last["x"] = np.array(x, dtype=float)
        return v

    def jac(x, k):
        g = model.gradients(x, vals(x))
        if g is None:
            raise _Stop()
        return g[k]
    try:
        res = minimize(lambda x: vals(x)[0], x0, jac=lambda x: jac(x, 0), method="SLSQP",
                       bounds=list(zip(LOWER, UPPER)), options={"ftol": SLSQP_FTOL, "maxiter": SLSQP_ITER},
                       constraints=[{"type": "ineq", "fun": lambda x: vals(x)[1], "jac": lambda x: jac(x, 1)}])
    except _Stop:
        return last["x"]
    return res.x if model.values(res.x) is not None else last["x"]


def _start(model, warm_start):
    if warm_start is not None:
        x = np.clip(np.asarray(warm_start.parameters, dtype=float), LOWER, UPPER)
        if model.values(x) is not None:
            return x
    best, best_key = None, None
    for p0 in COLD_PITCH0_DEG:
        for p1 in COLD_PITCH1_DEG:
            x = np.radians([p0, p1])
            v = model.values(x)
            if v is None:
                continue
            key = (v[1] >= 0.0, -v[0] if v[1] >= 0.0 else v[1])  # feasible first, then most left
            if best_key is None or key > best_key:
                best, best_key = x, key
    return best


def _newton(model, x, warm_start, *, max_margin, iterations=0) -> GuidanceSolution:
    """Newton-SQP on the KKT conditions of min f s.t. c >= 0 (or of max c).

    Hessians: from the warm start (nearby staging state), else fitted on a 9-point stencil
    and refitted while the steps are long; gradients by central differences every
    iteration (NEWTON_GRAD_STEP). Converged when the step's predicted gain is below
    MODEL_TOL (or a full step's below MODEL_TOL_STEP), its part along the floor below
    PARAM_TOL and an active floor is met within C_TOL_POLISHABLE; then the floor is
    polished along its normal to C_POLISH (that moves the propellant by lambda dc only).
    With the warm Hessians a warm solve takes 3-5 iterations (5 flights each).
    """
    v = model.values(x)
    hess = None
    lam = 0.0
    if warm_start is not None and warm_start.hessians is not None and warm_start.max_margin == max_margin:
        hess = [np.array(h) for h in warm_start.hessians]
        lam = warm_start.multiplier
    converged = False
    step_norm = 0.0 if hess is not None else math.inf  # warm Hessians: no refit to start
    active = False
    g = None
    it = iterations
    for it in range(iterations + 1, iterations + MAX_ITER + 1):
        g = model.gradients(x, v, central=True)
        if g is None:
            break
        hess = _hessians(model, x, v, hess, step_norm)
        if hess is None:
            break
        p, lam_new, active, gain = _qp_step(v, g, hess, lam, max_margin)
        small = _tangential(p, g[1], active) < PARAM_TOL
        if gain < MODEL_TOL and small and (not active or abs(v[1]) < C_TOL_POLISHABLE):
            converged = True
            lam = lam_new
            break
        step_norm = float(np.linalg.norm(p))
        if step_norm > MAX_STEP:
            p *= MAX_STEP / step_norm
        xn, vn, t = _line_search(model, x, v, p, step_norm, 2.0 * abs(lam_new) + 1e-4, max_margin)
        if vn is None:
            break
        x, v, lam = xn, vn, lam_new
        if t == 1.0 and gain < MODEL_TOL_STEP and small and (not active or abs(v[1]) < C_TOL_POLISHABLE):
            # a full Newton step predicted to gain < MODEL_TOL_STEP leaves ~rho^2 of that,
            # rho the relative error of the (warm) Hessians, ~0.01: below MODEL_TOL, so
            # converged without the next gradient
            converged = True
            break
    if converged and active and not max_margin:
        x, v = _polish_floor(model, x, v, g[1])
    return _solution(model, x, hess, lam, max_margin, it, converged)


def _hessians(model, x, v, hess, step_norm):
    """The Hessians for this iteration: refitted on the stencil when there are none or the
    last step was long (the previous ones if the stencil cannot be flown); None: none."""
    if hess is None or step_norm > FRESH_HESSIAN:
        fitted = model.hessians(x, v)
        if fitted is not None:
            return fitted
    return hess


def _line_search(model, x, v, p, step_norm, mu, max_margin):
    """Backtracking on the exact-penalty merit (``mu`` > the multiplier suffices); a point
    that cannot be flown also shortens the step. (x, values, step fraction); values None:
    no acceptable point down to a thousandth of the step."""
    merit0 = _merit(v, mu, max_margin)
    t = 1.0
    while t >= 1e-3:
        xn = np.clip(x + t * p, LOWER, UPPER)
        vn = model.values(xn)
        if vn is not None and (step_norm < 1e-4 or _merit(vn, mu, max_margin) <= merit0 + 1e-12):
            return xn, vn, t
        t *= 0.5
    return x, None, t


def _solution(model, x, hess, lam, max_margin, iterations, converged) -> GuidanceSolution:
    """The GuidanceSolution at the law ``x`` (its flight, feasibility and warm start)."""
    result = model.flight(x)
    feasible = not isinstance(result, AnalysisError) and result.coast_floor_margin >= -C_TOL * MARGIN_SCALE
    warm = WarmStart(parameters=(float(x[0]), float(x[1])),
                     hessians=tuple(tuple(map(tuple, h)) for h in hess) if hess is not None else None,
                     multiplier=float(lam), max_margin=max_margin)
    return GuidanceSolution(warm_start=warm, result=result, flights=0, iterations=iterations,
                            feasible=feasible, converged=converged)


def _tangential(p, c_grad, active) -> float:
    """Length of the step ``p`` along the floor (active), else its whole length [rad]."""
    if not active:
        return float(np.linalg.norm(p))
    tangent = np.array([-c_grad[1], c_grad[0]])
    return float(abs(p @ tangent) / (np.linalg.norm(tangent) or 1.0))


def _polish_floor(model, x, v, c_grad):
    """Secant steps along the floor's normal until |c| < C_POLISH (moves f by lambda dc only)."""
    n = c_grad / (c_grad @ c_grad)
    for _ in range(4):
        if abs(v[1]) < C_POLISH:
            break
        xn = np.clip(x - v[1] * n, LOWER, UPPER)
        vn = model.values(xn)
        if vn is None:
            break
        x, v = xn, vn
    return x, v


def _merit(v, mu, max_margin):
    if max_margin:
        return -v[1]
    return v[0] + mu * max(0.0, -v[1])


def _qp_step(v, g, hess, lam, max_margin):
    """(step p, multiplier, floor active, predicted gain) of the local QP
    min g_f p + p W p / 2 s.t. c + g_c p >= 0, W = H_f - lambda H_c (L = f - lambda c);
    for max c: Newton on -c."""
    if max_margin:
        p = _newton_step(-g[1], -hess[1])
        return p, 0.0, False, float(-(-g[1] @ p) - 0.5 * p @ -hess[1] @ p)
    f_grad, c_grad = g[0], g[1]
    w = hess[0] - lam * hess[1]
    p_free = _newton_step(f_grad, w)
    gain_free = float(-(f_grad @ p_free) - 0.5 * p_free @ w @ p_free)
    if v[1] + c_grad @ p_free >= 0.0 and v[1] > C_TOL:
        return p_free, 0.0, False, gain_free  # floor inactive
    # floor active: [W -a; a' 0] [p; lambda] = [-g; -c], W made positive along the floor
    tangent = np.array([-c_grad[1], c_grad[0]])
    tangent /= np.linalg.norm(tangent) or 1.0
    curv = tangent @ w @ tangent
    if curv <= 1e-6:
        w = w + (1e-6 - curv + 1.0) * np.outer(tangent, tangent)
    kkt = np.block([[w, -c_grad[:, None]], [c_grad[None, :], np.zeros((1, 1))]])
    try:
        sol = np.linalg.solve(kkt, np.concatenate([-f_grad, [-v[1]]]))
    except np.linalg.LinAlgError:
        return p_free, 0.0, False, gain_free
    p, lam_new = sol[:2], float(sol[2])
    if lam_new < 0.0 and v[1] >= 0.0:  # the floor pulls the wrong way: leave it
        return p_free, 0.0, False, gain_free
    # predicted gain along the floor: the tangential part of the step
    pt = (p @ tangent) * tangent
    gain = float(abs((f_grad - lam_new * c_grad) @ pt) + 0.5 * abs(pt @ w @ pt))
    return p, max(lam_new, 0.0), True, gain


def _newton_step(grad, hess):
    """-H^-1 g with H shifted to be positive definite (a descent step far from the optimum)."""
    evals = np.linalg.eigvalsh(hess)
    shift = max(0.0, 1e-6 - evals[0]) + (1.0 if evals[0] <= 1e-6 else 0.0)
    return -np.linalg.solve(hess + shift * np.eye(2), grad)
