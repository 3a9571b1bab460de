"""Reduced-space closure of a design whose upper stage steers itself (``tsto close``).

With guidance "optimal" both mission requirements are active at the closure's optimum:
first-stage propellant short of what the glide back allows leaves staging speed unused, and
propellant left in orbit is propellant carried for nothing. For a given staging angle the two
requirements then fix the two propellant loads, and the closure is a one-dimensional search:

- inner: Newton on (first-stage, upper-stage propellant) for downrange at landing
  = ``TARGET[0]`` and propellant remaining = ``TARGET[1]`` (both inside their acceptance
  band ``BAND``; a load may instead rest on the bound it is pushed past, its requirement met
  there), Newton steps damped to ``MAX_STEP`` of a load's range, with one Jacobian of
  (downrange, propellant remaining, PMF) over the three variables: first the model's totals
  at the start (OpenMDAO's compute_totals from the partials: the upper stage's exact
  sensitivities, the first-stage block by its differences), then updated by Broyden's rule
  after every step at one staging angle, the totals again when Newton stalls, and
  interpolated between the nearest solved angles for a new one (whose loads are predicted
  from the solved neighbours); a trial angle is solved into ``SEARCH_BAND``, the best one
  at the end into ``BAND``;
- outer: SciPy's Brent search (``minimize_scalar(method="brent")``) of the PMF over the
  staging angle, in a bracket found from the start angle by golden steps downhill capped
  at ``MAX_EXPAND_DEG``, to ``XATOL_DEG``; an angle outside its bounds or without an inner
  solution scores above any PMF; each value is the PMF at the inner solution corrected to
  the band's centre by the Jacobian (so that where in the band a solve stops adds no noise).

Each design vector is run once (a cache by design vector) on one Mission problem, whose
upper-stage guidance warm-starts from the previous flight. The result is "closed" only when
the optimality conditions hold (:func:`multipliers`): both requirements active with
multipliers of the right sign (relaxing either would lower the PMF), the staging angle at a
bracketed minimum or on its bound, every other constraint satisfied. Otherwise the caller falls
back to the general optimizer path (:func:`tsto_mdo.drivers.close.close`): this scheme is not
the problem's answer there.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import openmdao.api as om

from .. import names
from ..outdir import atomic_write_text
from ..registry import DOWNRANGE_AT_LANDING, PROPELLANT_MASS_FRACTION, PROPELLANT_REMAINING

THETA, M1, M2 = ("trajectory.staging_flight_path_angle_deg", "first_stage.propellant_mass_kg",
                 "upper_stage.propellant_mass_kg")
DOWNRANGE, REMAINING, PMF = DOWNRANGE_AT_LANDING, PROPELLANT_REMAINING, PROPELLANT_MASS_FRACTION
ALGORITHM = "reduced-space Newton + Brent"  # the summary's optimization.algorithm
# Accepted inner solution: 0 to 10 m short of the runway (the repeated-run scatter of one
# design is ~1 m, tsto_mdo.drivers.optimize), 0 to 20 g of propellant left. Each costs at most
# ~5e-6 PMF at the baseline's optimum, whose multipliers are 9.3e-5 PMF per km of downrange
# and 2.3e-4 per kg of propellant left (a kg more in orbit takes ~50 kg more loaded: the
# heavier stage stages slower). The solve aims at the band's centre.
BAND = np.array([[-0.01, 0.0], [0.0, 0.02]])
TARGET = BAND.mean(axis=1)
MAX_INNER = 10
MAX_STEP = 0.15  # of a load's range per Newton step
STALL = 0.5  # a Newton step that does not halve the scaled residual: refresh the Jacobian
# The search solves each trial staging angle only into this wider band around the centre
# (100 m, 200 g): the PMF it compares is corrected to the centre by the Jacobian, whose
# few-% error leaves <= 3e-6 PMF of that correction (multipliers above), against ~1e-4 PMF
# between the trial angles near the optimum; only the best angle is then solved into BAND
# (measured on the baseline: the last Newton steps into BAND were ~1/4 of the runs)
SEARCH_BAND = TARGET[:, None] + np.array([[-0.1, 0.1], [-0.2, 0.2]])
# staging-angle resolution of the outer search: the PMF is flat near its optimum (within
# 1e-5 of it over +-1 deg on the baseline), below that the corrected PMF is noise
XATOL_DEG = 0.5
BRACKET_DEG = 1.0  # the search's first step from the start angle
# the bracket's further steps downhill: each the last x golden ratio, at most this [deg]
# (SciPy's bracket grows without a cap: on the baseline it tried 84.2 deg after 81.6, far
# into the loads' bounds, where the predicted loads are poor: 4 runs to solve)
MAX_EXPAND_DEG = 1.5
GOLDEN = 1.618033988749895
PENALTY = 1.0  # a staging angle with no inner solution: above any PMF (< 1)
# a violation below this (scaled) is the guidance's own: it holds the coast on the floor to
# 1e-6 m when the floor binds (tsto_mdo.drivers.optimize.UNTIGHTENED); measured 1.4e-10
VIOLATION_TOL = 1e-6


@dataclass
class Point:
    x: tuple  # (staging angle deg, first-stage propellant kg, upper-stage propellant kg)
    c: np.ndarray | None = None  # (downrange km, propellant remaining kg, PMF)
    failed: str | None = None
    violation: float = 0.0  # largest scaled violation of the other constraints (0: none)
    summary: dict | None = None
    pinned: np.ndarray | None = None  # solved: the loads held on a bound (see ReducedClosure.inner)
    jac: np.ndarray | None = None  # solved: the Jacobian there

    def band_ok(self, band=BAND) -> np.ndarray:
        return (self.c[:2] >= band[:, 0]) & (self.c[:2] <= band[:, 1])


@dataclass
class ClosureModel:
    """The case's Mission, run once per design vector (``points``: every run, in order)."""
    config: object
    comm: object = None
    points: list = field(default_factory=list)
    cache: dict = field(default_factory=dict)
    verbose: bool = False  # one progress line per run, as the optimizer path prints
    fd_runs: int = 0  # first-stage block runs inside the totals' differences
    linearizations: int = 0  # totals taken

    def __post_init__(self):
        from ..groups.mission import build_mission_problem
        from .optimize import constraint_specs
        self.prob = build_mission_problem(self.config, comm=self.comm)
        self.others = [s for s in constraint_specs(self.config) if s[0] not in (DOWNRANGE, REMAINING)]
        self.state = None  # the design vector the problem holds
        self.t_start = time.perf_counter()

    def __call__(self, x) -> Point:
        import openmdao.api as om

        from ..reporting.mission_summary import mission_summary
        from .run_case import _failure
        key = tuple(float(v) for v in x)
        if key in self.cache:
            return self.cache[key]
        for name, v in zip((THETA, M1, M2), key):
            self.prob.set_val(names.variable(name), v, units=names.units(name))
        p, t0 = Point(key), time.perf_counter()
        try:
            self.prob.run_model()
        except (om.AnalysisError, RuntimeError) as exc:
            p.failed = _failure(exc, self.prob)
        if p.failed is None:
            p.c = np.array([self._get(n) for n in (DOWNRANGE, REMAINING, PMF)])
            p.violation = max([0.0] + [self._violation(*s) for s in self.others])
            p.summary = mission_summary(self.prob, self.design_config(key), wall_time=time.perf_counter() - t0)
        self.state = key
        self.points.append(p)
        self.cache[key] = p
        if self.verbose:
            from .optimize import print_evaluation
            row = _history_row(len(self.points), p)
            print_evaluation({**row, "time_s": time.perf_counter() - self.t_start}, p.failed)
        return p

    def _get(self, name: str) -> float:
        return float(self.prob.get_val(names.variable(name), units=names.units(name))[0])

    def totals(self, p: Point) -> np.ndarray:
        """(3, 3) Jacobian of (downrange, propellant remaining, PMF) over (staging angle,
        first-stage, upper-stage propellant) at solved-run ``p``, in the case's units: the
        model's totals from its partials (OpenMDAO's compute_totals; the upper stage's exact
        sensitivities, the first-stage block by its differences, counted in ``fd_runs``)."""
        from ..groups.mission import first_stage_fd_runs
        if self.state != p.x:  # the totals linearise the problem's current point
            self.cache.pop(p.x, None)
            self(p.x)
        of, wrt = [names.variable(n) for n in (DOWNRANGE, REMAINING, PMF)], [names.variable(n) for n in (THETA, M1, M2)]
        before = first_stage_fd_runs(self.prob)
        jac = self.prob.compute_totals(of=of, wrt=wrt, return_format="array")
        self.fd_runs += first_stage_fd_runs(self.prob) - before
        self.linearizations += 1
        return jac * np.outer(self._factors(of, (DOWNRANGE, REMAINING, PMF)), 1.0 / self._factors(wrt, (THETA, M1, M2)))

    def _factors(self, paths, keys) -> np.ndarray:
        """Per variable: its case units per model unit (a linear factor: km, kg, deg)."""
        import openmdao.api as om
        meta = {m["prom_name"]: m["units"] for m in self.prob.model.get_io_metadata(
            metadata_keys=["units"], get_remote=True).values()}
        return np.array([1.0 if meta[path] is None else om.convert_units(1.0, meta[path], names.units(key))
                         for path, key in zip(paths, keys)])

    def _violation(self, name, lo, up, ref) -> float:
        v = self._get(name)
        return max(0.0 if lo is None else (lo - v) / ref, 0.0 if up is None else (v - up) / ref)

    def design_config(self, x):
        from ..case import with_overrides
        return with_overrides(self.config, dict(zip((THETA, M1, M2), (float(v) for v in x))))


class ReducedClosureFailed(Exception):
    """The reduced-space scheme cannot answer for this design (the general path must)."""


def broyden(jac: np.ndarray, a: Point, b: Point) -> np.ndarray:
    """Broyden's update of ``jac`` by the step from run ``a`` to run ``b``."""
    s = np.array(b.x) - np.array(a.x)
    if a.c is None or b.c is None or not np.any(s):
        return jac
    return jac + np.outer((b.c - a.c) - jac @ s, s) / float(s @ s)


def multipliers(jac: np.ndarray, pinned) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange multipliers of the inner solution: (mu_D, mu_P) of downrange <= 0 and
    propellant remaining >= 0 from grad_m PMF = -mu_D grad_m D + mu_P grad_m P over the free
    loads (0 for a pinned load's requirement), and each pinned load's stationarity residual
    (the PMF's slope along it beyond the requirements'). Optimal: mu >= 0, and a load pinned
    on its upper bound with a residual <= 0 (the PMF would fall further past it), on its
    lower with >= 0."""
    free = ~np.asarray(pinned, bool)
    a = np.column_stack([-jac[0, 1:], jac[1, 1:]])
    mu = np.zeros(2)
    if np.any(free):
        mu[free] = np.linalg.solve(a[np.ix_(free, free)], jac[2, 1:][free])
    return mu, jac[2, 1:] - a @ mu


@dataclass
class ReducedClosure:
    """The search's state: the model, the Jacobian, the solved staging angles, the bounds."""
    model: ClosureModel
    bounds: dict  # variable name -> (lower, upper)
    jac: np.ndarray | None = None
    last: Point | None = None
    solved: dict = field(default_factory=dict)  # staging angle -> in-band Point
    outer: int = 0  # outer function evaluations (staging angles tried)
    values: dict = field(default_factory=dict)  # staging angle -> objective (Brent asks again)
    gradients: int = 0  # Jacobians from the model's totals

    def run(self, x) -> Point:
        """Run ``x``; a step in the loads at one staging angle updates the Jacobian (a change
        of staging angle is too far for a local update: measured, its Broyden update put the
        next prediction 50 kg of propellant off)."""
        p = self.model(x)
        if p.failed is None and self.last is not None and self.jac is not None \
                and self.last.x[0] == p.x[0]:
            self.jac = broyden(self.jac, self.last, p)
        if p.failed is None:
            self.last = p
        return p

    def root(self, p: Point, pinned=(False, False), jac=None) -> np.ndarray:
        """The loads that put the requirements of ``p`` on the band's centre (Newton, by
        ``jac``, default the current Jacobian); a pinned load stays and its requirement is
        dropped."""
        jac = self.jac if jac is None else jac
        free = ~np.asarray(pinned, bool)
        dm = np.zeros(2)
        if np.any(free):
            dm[free] = np.linalg.solve(jac[:2, 1:][np.ix_(free, free)], (TARGET - p.c[:2])[free])
        return np.array(p.x[1:]) + dm

    def start(self, x0) -> Point:
        p0 = self.run(x0)
        if p0.failed:
            raise ReducedClosureFailed(f"the start design cannot be analysed: {p0.failed}")
        self.jac = self.model.totals(p0)
        self.gradients += 1
        self.last = p0
        return p0

    def predict(self, theta: float) -> np.ndarray:
        """Loads at ``theta``: the solved loads of the (up to) three nearest solved staging
        angles, interpolated by a polynomial in the angle; with none solved yet, the Jacobian
        from the last design."""
        if len(self.solved) >= 2:
            near = sorted(self.solved, key=lambda t: abs(t - theta))[:3]
            roots = np.array([self.root(self.solved[t], self.solved[t].pinned, self.solved[t].jac) for t in near])
            return np.array([np.polyval(np.polyfit(near, roots[:, k], len(near) - 1), theta)
                             for k in range(2)])
        ref = next(iter(self.solved.values())) if self.solved else self.last
        rhs = TARGET - ref.c[:2] - self.jac[:2, 0] * (theta - ref.x[0])
        return np.array(ref.x[1:]) + np.linalg.solve(self.jac[:2, 1:], rhs)

    def inner(self, theta: float, band=SEARCH_BAND) -> Point | None:
        """The solved design at ``theta`` (None: none within the loads' bounds). Solved: each
        requirement in its band, or its load on the bound Newton pushes it past with the
        requirement met there (first-stage propellant at its upper bound short of the
        runway: the glide back has slack; the optimality conditions allow it)."""
        lo = np.array([self.bounds[M1][0], self.bounds[M2][0]])
        hi = np.array([self.bounds[M1][1], self.bounds[M2][1]])
        m, before, out_before = self.predict(theta), math.inf, np.zeros(2, bool)
        self.jac_at(theta)
        for _ in range(MAX_INNER):
            m = np.clip(m, lo, hi)
            p = self.run((theta, *m))
            if p.failed:
                return None
            pinned, out = self._pinned(p, m, lo, hi)
            if np.any(out & out_before):  # pushed past a bound twice, its requirement unmet
                return None
            if not np.any(out) and np.all(pinned | p.band_ok(band)):
                p.pinned, p.jac = pinned, self.jac.copy()
                self.solved[theta] = p
                return p
            now = float(np.max(np.where(pinned, 0.0, np.abs(p.c[:2] - TARGET) / np.diff(BAND, axis=1)[:, 0])))
            if now > STALL * before and not self.refresh(p):  # Newton stalls: a fresh Jacobian
                return None
            m, before, out_before = self._step(p, m, pinned, hi - lo), now, out
        return None

    def jac_at(self, theta: float) -> None:
        """The loads' Jacobian columns at ``theta``: interpolated, linearly in the angle, from
        those of the two nearest solved angles (they change fast with it: downrange per kg of
        first-stage propellant 4.6 m at 79 deg, 1.4 m at 82 deg on the baseline)."""
        if len(self.solved) < 2:
            return
        a, b = sorted(self.solved, key=lambda t: abs(t - theta))[:2]
        w = min(max((theta - a) / (b - a), 0.0), 1.0)  # no extrapolation: the nearer's beyond them
        self.jac[:, 1:] = (1 - w) * self.solved[a].jac[:, 1:] + w * self.solved[b].jac[:, 1:]

    def _step(self, p: Point, m, pinned, span) -> np.ndarray:
        """The Newton step, shortened to at most ``MAX_STEP`` of each load's range (far from
        the solution the linear model is not to be trusted: measured, from 88 km short of
        the runway it asked for 22 t more first-stage propellant)."""
        dm = self.root(p, pinned) - m
        scale = min(1.0, float(np.min(MAX_STEP * span / np.maximum(np.abs(dm), 1e-12))))
        return m + scale * dm

    def _pinned(self, p: Point, m, lo, hi):
        """Per load: (on the bound its Newton step leaves, with its requirement met; on that
        bound with its requirement unmet)."""
        step = self.root(p) - m
        at = ((m <= lo) & (step < 0)) | ((m >= hi) & (step > 0))
        met = np.array([p.c[0] <= BAND[0, 1], p.c[1] >= BAND[1, 0]])
        return at & met, at & ~met

    def refresh(self, p: Point) -> bool:
        """The Jacobian anew, the model's totals at ``p`` (:meth:`ClosureModel.totals`)."""
        try:
            self.jac = self.model.totals(p)
        except (om.AnalysisError, RuntimeError):
            return False
        self.last = p
        self.gradients += 1
        return True

    def corrected(self, p: Point) -> float:
        """The PMF of solved ``p`` moved, by the Jacobian, to the loads that put its free
        requirements on the band's centre (where in the band a solve stops adds no noise)."""
        return float(p.c[2] + p.jac[2, 1:] @ (self.root(p, p.pinned, p.jac) - np.array(p.x[1:])))

    def objective(self, theta: float) -> float:
        theta = float(theta)
        lo, hi = self.bounds[THETA]
        if not lo <= theta <= hi:  # outside the bounds: above any PMF, rising away from them
            return PENALTY + max(lo - theta, theta - hi)
        if theta not in self.values:
            self.outer += 1
            p = self.inner(theta)
            self.values[theta] = PENALTY if p is None else self.corrected(p)
        return self.values[theta]

    def bracket(self, theta0: float) -> tuple[float, float, float]:
        """(a, b, c), b between, f(b) below f(a) and f(c): from the start angle and one
        BRACKET_DEG step, golden steps downhill capped at MAX_EXPAND_DEG; past a bound the
        objective is the penalty, so a minimum on the bound is bracketed too."""
        lo, hi = self.bounds[THETA]
        a = min(max(theta0, lo), hi - BRACKET_DEG)
        b = a + BRACKET_DEG
        # b solved first, from the start design's Jacobian (a's loads are as far from the
        # start's: measured on the baseline, 4 runs to solve b, then 3 for a)
        if self.objective(b) > self.objective(a):
            a, b = b, a
        step = b - a
        for _ in range(int(math.ceil((hi - lo) / MAX_EXPAND_DEG)) + 2):
            step = math.copysign(min(abs(step) * GOLDEN, MAX_EXPAND_DEG), step)
            c = min(max(b + step, lo), hi) if lo < b < hi else b + step
            if self.objective(c) > self.objective(b):
                return a, b, c
            a, b = b, c
        raise ReducedClosureFailed("the staging-angle search found no bracket of the PMF's minimum")

    def minimise(self, theta0: float) -> Point:
        """Brent's search in the bracket of :meth:`bracket` (capped golden steps downhill from
        the start angle, so the trial angles stay near the solved ones, where the predicted
        loads are good), then the best angle solved into the final band."""
        from scipy.optimize import minimize_scalar
        lo, hi = self.bounds[THETA]
        try:
            res = minimize_scalar(self.objective, bracket=self.bracket(theta0), method="brent",
                                  options={"xtol": XATOL_DEG / (2.0 * max(abs(hi), 1.0))})
        except (ValueError, RuntimeError) as exc:  # no bracket found (scipy's own errors)
            raise ReducedClosureFailed(f"the staging-angle search failed: {exc}") from None
        if not self.solved:
            raise ReducedClosureFailed("no staging angle has both requirements met within the loads' bounds")
        self.result = res
        theta = min(self.solved, key=lambda t: self.corrected(self.solved[t]))
        best = self.inner(theta, BAND)  # from the search's solution there: one Newton step or two
        if best is None:
            raise ReducedClosureFailed(f"the best staging angle ({theta:.3f} deg) has no solution in the final band")
        return best


def reduced_closure(config, bounds: dict, comm=None, model: ClosureModel | None = None
                    ) -> tuple[ReducedClosure, Point, dict]:
    """Close ``config`` (its design variables at their start values) in the reduced space.

    ``bounds``: variable name -> (lower, upper). Returns the search, the best in-band design
    and its optimality record; raises :class:`ReducedClosureFailed` where the scheme does not
    hold (no inner solution, an analysis failure, another constraint violated, a multiplier
    of the wrong sign): the general optimizer path must answer there. ``model``: the
    :class:`ClosureModel` to run (a new one of ``config`` if None)."""
    model = model or ClosureModel(config, comm)
    search = ReducedClosure(model, bounds)
    try:
        return _search(config, search, bounds)
    except ReducedClosureFailed as exc:
        exc.model_runs = len(model.points)  # spent before the general path takes over
        raise


def _search(config, search: ReducedClosure, bounds: dict):
    model = search.model
    search.start((config.trajectory.staging_flight_path_angle_deg, config.first_stage.propellant_mass_kg,
                  config.upper_stage.propellant_mass_kg))
    best = search.minimise(config.trajectory.staging_flight_path_angle_deg)
    failed = [p for p in model.points if p.failed]
    if failed:
        raise ReducedClosureFailed(f"a trial design cannot be analysed: {failed[0].failed}")
    if any(p.violation > VIOLATION_TOL for p in search.solved.values()):
        raise ReducedClosureFailed("another constraint is violated at a solved staging angle")
    record = optimality(search, best, bounds)
    if not record["optimal"]:
        raise ReducedClosureFailed(record["reason"])
    return search, best, record


def optimality(search: ReducedClosure, best: Point, bounds: dict) -> dict:
    """The optimality record of the reduced search's best design (see :func:`multipliers`);
    ``optimal`` and, when not, the ``reason``."""
    mu, slope = multipliers(best.jac, best.pinned)
    lo, hi = bounds[THETA]
    theta = best.x[0]
    on_bound = "lower" if theta - lo <= XATOL_DEG else "upper" if hi - theta <= XATOL_DEG else ""
    record = {"scheme": "reduced", "multiplier_downrange_per_km": float(mu[0]),
              "multiplier_propellant_per_kg": float(mu[1]),
              "pinned_loads": [n for n, q in zip((M1, M2), best.pinned) if q],
              "staging_angle": f"on its {on_bound} bound" if on_bound else f"bracketed minimum to {XATOL_DEG} deg",
              "outer_evaluations": search.outer, "optimal": True, "reason": ""}
    m = np.array(best.x[1:])
    upper = m >= np.array([bounds[M1][1], bounds[M2][1]])
    wrong = [f"{n} pinned with the PMF's slope {g:+.3g} per kg pointing inside" for n, q, up, g
             in zip((M1, M2), best.pinned, upper, slope) if q and (g > 0 if up else g < 0)]
    if np.any((mu <= 0.0) & ~best.pinned):
        wrong.append(f"a requirement's multiplier is not positive (downrange {mu[0]:.3g} per km, "
                     f"propellant {mu[1]:.3g} per kg): it does not bind")
    if not search.result.success:
        wrong.append(f"the staging-angle search stopped: {search.result.message}")
    if wrong:
        record.update(optimal=False, reason="; ".join(wrong))
    return record


def close_reduced(problem, out_dir=None, comm=None, verbose: bool = False):
    """The reduced-space closure of ``problem`` (a :func:`tsto_mdo.drivers.close.closure_config`
    case) as an :class:`~tsto_mdo.drivers.optimize.OptimizationResult` and its optimality
    record; writes what ``tsto optimize`` writes when ``out_dir`` is given (the plots only
    then: a sweep's closures make none)."""
    from pathlib import Path

    from .optimize import OptimizationResult, _terminate_as_interrupt
    bounds = {d.name: (d.lower, d.upper) for d in problem.optimize.design_variables}
    t0 = time.perf_counter()
    model = ClosureModel(problem, comm, verbose=verbose)
    try:
        with _terminate_as_interrupt(out_dir is not None):
            search, best, record = reduced_closure(problem, bounds, comm=comm, model=model)
    except KeyboardInterrupt as exc:  # SIGINT or SIGTERM: write what was found, then stop
        raise _interrupted(exc, model, problem, out_dir, time.perf_counter() - t0) from None
    wall = time.perf_counter() - t0
    design = dict(zip((THETA, M1, M2), best.x))
    history = _history(model)
    summary = best.summary
    summary["optimization"] = {
        "success": True, "message": "", "driver": "scipy", "algorithm": ALGORITHM,
        "iterations": search.outer, "evaluations": len(model.points), "failed_evaluations": 0,
        "gradient_evaluations": search.gradients, "failed_gradients": 0, "one_sided_gradients": 0,
        "model_runs": len(model.points) + model.fd_runs, "wall_time_s": wall, "worst_violation": _requirement_violation(best),
        "feasibility_tolerance": 0.0, "design": design}
    result = OptimizationResult(success=True, report="", summary=summary, design=design, history=history,
                                wall_time=wall, iterations=search.outer, evaluations=len(model.points),
                                gradient_evaluations=search.gradients, model_runs=len(model.points) + model.fd_runs,
                                problem=model.prob)
    result.report = _report(problem, best, search, wall)
    if out_dir is not None:
        _write_outputs(model, best, result, Path(out_dir))
    return result, record


def _history_row(evaluation: int, p: Point) -> dict:
    """The history row of one model run, as the optimizer path's (tsto_mdo.drivers.optimize)."""
    return {"evaluation": evaluation, "failed": p.failed, "objective": None if p.c is None else float(p.c[2]),
            "worst_violation": _requirement_violation(p), **dict(zip((THETA, M1, M2), p.x))}


def _history(model: ClosureModel) -> list[dict]:
    """One row per model run."""
    return [_history_row(i + 1, p) for i, p in enumerate(model.points)]


def _interrupted(exc: KeyboardInterrupt, model: ClosureModel, problem, out_dir, wall: float):
    """The optimizer path's interrupt record (:func:`tsto_mdo.drivers.optimize.interrupted`:
    summary.json of the best feasible design so far, else the last one run, and the history
    CSV) for the runs of an interrupted reduced-space closure; the exception to raise."""
    from pathlib import Path

    from .optimize import interrupted
    summaries = {i + 1: p.summary for i, p in enumerate(model.points)}  # every run's is kept
    return interrupted(exc, None if out_dir is None else Path(out_dir), problem, "scipy", ALGORITHM,
                       _history(model), summaries, wall)


def _requirement_violation(p: Point) -> float:
    """Largest scaled violation of the two requirements and the other constraints (refs
    10 km and 10 kg, as the optimizer path's)."""
    if p.c is None:
        return math.inf
    return max(0.0, p.c[0] / 10.0, -p.c[1] / 10.0, p.violation)


def _report(problem, best: Point, search: ReducedClosure, wall: float) -> str:
    from ..reporting.mission_summary import mission_report
    from ..reporting.summary import format_table
    lines = [f"  {k:<40}{v:>14.6g}" for k, v in zip((THETA, M1, M2), best.x)]
    return "\n\n".join([
        mission_report(best.summary),
        "Optimum design variables\n" + "-" * 56 + "\n" + "\n".join(lines),
        format_table("Optimisation", {"optimizer": "reduced space: Newton on the loads, Brent on the staging angle",
                                      "success": True, "staging angles tried": search.outer,
                                      "model runs": len(search.model.points),
                                      "Jacobians (model totals)": search.gradients,
                                      "first-stage runs inside them": search.model.fd_runs,
                                      "wall time [s]": wall, "objective": float(best.c[2])})])


def _write_outputs(model: ClosureModel, best: Point, result, out) -> None:
    """optimum.toml, summary, history, convergence and the mission's plots of ``best`` (run
    again only if the problem holds another design: the plots read its state)."""
    from ..case import dump_case
    from ..reporting.mission_plots import plot_mission
    from ..reporting.optimization_plots import plot_convergence
    from ..reporting.summary import write_summary
    from .optimize import _write_history
    out.mkdir(parents=True, exist_ok=True)
    config = model.design_config(best.x)
    result.optimum_case = out / "optimum.toml"
    atomic_write_text(result.optimum_case, dump_case(config, header=(
        f"Optimum of case '{model.config.case.name}' found by tsto close (reduced space, "
        f"{len(model.points)} model runs, {result.wall_time:.1f} s).")))
    if model.state != best.x:
        model.cache.pop(best.x)
        model(best.x)
        result.model_runs += 1
        result.summary["optimization"]["model_runs"] += 1
    write_summary(result.summary, out)
    _write_history(result.history, out / "optimization_history.csv")
    plot_convergence(result.history, out / "convergence.png", title=f"{model.config.case.name} (reduced space)")
    plot_mission(model.prob, config, out)
