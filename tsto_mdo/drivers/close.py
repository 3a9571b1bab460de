"""`tsto close CASE`: the best this design can do, flying home and reaching orbit (thesis 5.1).

The thesis closed every design by hand: it chose the propellant split and the staging
angle until the spaceplane returned to the runway and the payload reached orbit, and
compared the upper-stage propellant fractions (PMF) of closed designs. This driver poses
that closure as the standard optimisation problem, so that a case needs no ``[optimize]``
block for it:

- objective: minimum upper-stage PMF;
- design variables: the staging flight-path angle, the first- and the upper-stage
  propellant, plus the angle-of-attack steps of the upper stage when it flies
  ``guidance = "steps"`` (a self-steering upper stage chooses its own);
- the upper stage steers itself (guidance "optimal") unless ``guidance`` says otherwise:
  alpha steps tuned for one staging state coast below the floor from most others (a new
  planform's start point), while the solved law flies from any; ``guidance = "steps"``
  (``tsto close --guidance steps``) closes with the case's own steps, as the thesis did;
- constraints: back on the runway (downrange at landing <= 0), orbit reached with
  propellant >= 0, and the case's ``[limits]`` (tsto_mdo.drivers.optimize adds them).

A case that has its own ``[optimize]`` design variables is closed with those instead.

A self-steering upper stage with the standard variables and no ``[limits]`` is closed in
the reduced space (:mod:`tsto_mdo.drivers.close_reduced`: both requirements are active at
its optimum, leaving the staging angle as the one free variable); every other closure, and
one where that scheme does not hold, by the optimizer (:func:`tsto_mdo.drivers.optimize.optimize`).

The result is "closed" when the optimum satisfies every constraint *and* the optimality
conditions hold there (for each free direction a requirement active or a variable on its
bound: :func:`general_optimality`, or the reduced scheme's multipliers); "not converged"
when it is feasible but they fail (the reason is kept); else "cannot close" with the
least-violating design found and the binding requirement (the constraint with the largest
scaled violation there). All are results (exit 0); only an analysis failure of the final
design is exit 1. Interrupted (SIGINT, SIGTERM) on the optimizer path, the summary of the
design so far is written with ``closure.status = "interrupted"``
(:class:`.optimize.OptimizationInterrupted`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..case import CaseConfig, CaseError, load_case, to_dict, with_overrides
from ..registry import PROPELLANT_MASS_FRACTION

# The upper-stage guidance `tsto close` flies unless told otherwise (None: the case's own).
DEFAULT_GUIDANCE = "optimal"

# Bounds of the closure variables: the staging angle over the range the thesis studied
# (section 4.3.1: 60-88 deg), each propellant load within -/+ 35 % of the case's own.
STAGING_ANGLE_BOUNDS_DEG = (60.0, 88.0)
PROPELLANT_RANGE = (0.65, 1.35)
# The upper-stage alpha steps: each angle within 25 deg of the case's (inside +-45), each
# duration from half to 1.5 times its own.
STEERING_AOA_SPAN_DEG = 25.0
STEERING_DURATION_RANGE = (0.5, 1.5)
# The first-stage ascent law's free parameters (``free_ascent``): the pull-up may start up to
# 40 s after the screen height and fly up to 8 deg above (or 4 deg below) alpha of max L/D.
ASCENT_BOUNDS = {"trajectory.ascent.pullup_delay_s": (0.0, 40.0),
                 "trajectory.ascent.pullup_extra_aoa_deg": (-4.0, 8.0)}


@dataclass
class ClosureResult:
    status: str  # "closed" | "cannot close" | "not converged" (feasible, not an optimum)
    binding_requirement: str  # the constraint that binds (or is most violated)
    worst_violation: float
    propellant_mass_fraction: float
    optimization: object  # tsto_mdo.drivers.optimize.OptimizationResult
    report: str


def closure_design_variables(config: CaseConfig, *, free_ascent: bool = False) -> list[dict]:
    """The standard closure variables of ``config`` as ``[optimize.design_variables]`` entries
    (``free_ascent``: with the first-stage ascent law's two parameters)."""
    lo_a, hi_a = STAGING_ANGLE_BOUNDS_DEG
    dvs = [{"name": "trajectory.staging_flight_path_angle_deg", "lower": lo_a, "upper": hi_a}]
    for stage in ("first_stage", "upper_stage"):
        m = getattr(config, stage).propellant_mass_kg
        dvs.append({"name": f"{stage}.propellant_mass_kg", "lower": PROPELLANT_RANGE[0] * m,
                    "upper": PROPELLANT_RANGE[1] * m})
    if getattr(config.upper_stage, "guidance", "steps") == "steps":
        for i, step in enumerate(config.upper_stage.steering):
            a = step.aoa_deg
            dvs.append({"name": f"upper_stage.steering[{i}].aoa_deg",
                        "lower": max(-45.0, a - STEERING_AOA_SPAN_DEG),
                        "upper": min(45.0, a + STEERING_AOA_SPAN_DEG)})
            if step.duration_s > 0.0:
                dvs.append({"name": f"upper_stage.steering[{i}].duration_s",
                            "lower": STEERING_DURATION_RANGE[0] * step.duration_s,
                            "upper": min(3000.0, STEERING_DURATION_RANGE[1] * step.duration_s)})
    if free_ascent:
        dvs += [{"name": k, "lower": lo, "upper": hi} for k, (lo, hi) in ASCENT_BOUNDS.items()]
    return dvs


def closure_config(config: CaseConfig, *, free_ascent: bool = False) -> CaseConfig:
    """``config`` with the closure problem as its ``[optimize]`` table (its own design
    variables, when it names some, are kept)."""
    if config.optimize.design_variables:
        return config
    raw_opt = to_dict(config.optimize)
    raw_opt["design_variables"] = closure_design_variables(config, free_ascent=free_ascent)
    raw_opt["objective"] = PROPELLANT_MASS_FRACTION
    # central differences: the event-driven trajectories are piecewise smooth, and a forward
    # step that crosses a segment change points the line search the wrong way (measured: the
    # guided baseline closes in 6 SLSQP iterations with central, wanders 40 with forward)
    raw_opt["fd_form"] = "central"
    # the PMF moves by ~1e-3 over the closure's range: scaled by 1e-3, the optimizer's
    # tolerance (1e-4) resolves it to ~1e-7 instead of stopping within 1e-4 of the optimum
    # (measured: boostback 2 % stopped 4.7 km short of the runway, 16 kg of propellant spare)
    raw_opt["objective_ref"] = 1e-3
    return with_overrides(config, {"optimize": raw_opt})


def with_closure_guidance(config: CaseConfig, guidance: str | None) -> CaseConfig:
    """``config`` flying ``guidance`` (None or its own: unchanged), as :func:`close` flies it;
    refused when that would leave keys the case sets unused (its own design variables on
    alpha steps a self-steering stage does not fly) or missing (guidance "steps" without steps)."""
    if guidance is None or guidance == config.upper_stage.guidance:
        return config
    where = f"{config.source}: " if config.source else ""
    if guidance == "steps":
        if not config.upper_stage.steering:
            raise CaseError(f"{where}guidance 'steps': the case has no [[upper_stage.steering]] steps to "
                            "fly; add them, or close with the self-steering upper stage "
                            "(tsto close without --guidance)")
        return with_overrides(config, {"upper_stage.guidance": guidance})
    own = [d.name for d in config.optimize.design_variables if d.name.startswith("upper_stage.steering")]
    if own:
        raise CaseError(f"{where}[optimize] design variable {own[0]!r} is an alpha step, which guidance "
                        f"{guidance!r} does not fly; close this case with --guidance steps, or remove "
                        "the steering design variables")
    return with_overrides(config, {"upper_stage.guidance": guidance, "upper_stage.steering": []})


def binding_requirement(summary: dict) -> tuple[str, float]:
    """(name, margin) of the constraint with the smallest margin in a run summary. The
    coast-floor margin of a self-steering upper stage only counts when it fails: its inner
    solve holds the coast on the floor (margin 0) whenever the floor binds; so does the load
    cap of a load-limited return, which its guidance holds."""
    from ..reporting.mission_summary import LOAD_LIMITED_RETURN
    rows = [r for r in summary.get("constraints") or []
            if ("coast-floor" not in r["name"] and LOAD_LIMITED_RETURN not in r["name"]) or not r["passed"]]
    if not rows:
        return "none (the analysis failed)", float("-inf")
    row = min(rows, key=lambda r: r["margin"] / max(abs(r["limit"]), 1.0) if r["limit"] else r["margin"])
    return row["name"], float(row["margin"])


def _record_interrupted(exc, out_dir) -> None:
    """The ``closure`` entry of an interrupted closure's summary: status "interrupted", and the
    binding requirement of the design it reports (:class:`.optimize.OptimizationInterrupted`)."""
    summary = exc.summary
    name, margin = binding_requirement(summary)
    summary["closure"] = {"status": "interrupted", "binding_requirement": name, "binding_margin": margin,
                          "worst_violation": summary["optimization"]["worst_violation"],
                          "propellant_mass_fraction": summary.get("upper_stage", {}).get(
                              "propellant_mass_fraction"), "optimizer_converged": False}
    if out_dir is not None:
        from ..reporting.summary import write_summary
        write_summary(summary, Path(out_dir))


def reduced_applies(config: CaseConfig, free_ascent: bool = False) -> bool:
    """Whether the reduced-space scheme (:mod:`tsto_mdo.drivers.close_reduced`) poses this
    closure: a self-steering upper stage, the standard three variables, no case constraints
    and no enabled ``[limits]`` (those may bind instead of a requirement)."""
    from ..groups.mission import LIMITS
    return (config.upper_stage.guidance != "steps" and not free_ascent
            and not config.optimize.design_variables and not config.optimize.constraints
            and not any(getattr(config.limits, attr) > 0 for _, attr in LIMITS))


def close(path_or_config, out_dir: str | Path | None = None, *, verbose: bool = True,
          comm=None, free_ascent: bool = False, guidance: str | None = DEFAULT_GUIDANCE,
          start: dict | None = None) -> ClosureResult:
    """Close the design (see module docstring); writes what ``tsto optimize`` writes, and
    ``closure`` in the summary: status, binding requirement, worst violation, optimality.
    ``guidance``: the upper stage's mode for the closure, "optimal" (the default: it steers
    itself, the case's alpha steps are not flown), "steps" (the case's steps, free within
    bounds) or "dymos"; None flies the case's own (the closed sweeps of
    tsto_mdo.drivers.doe_close). ``start``: design
    variable -> start value (a second start, e.g. a closed neighbour's optimum; the bounds stay
    the case's own).

    A self-steering upper stage with the standard variables is closed in the reduced space
    (:mod:`tsto_mdo.drivers.close_reduced`); where that scheme does not hold (another
    constraint binds, no inner solution, a requirement does not bind) and for every other
    closure, the general optimizer path (:func:`tsto_mdo.drivers.optimize.optimize`), whose
    feasible result is "closed" only when :func:`general_optimality` holds."""
    config = path_or_config if isinstance(path_or_config, CaseConfig) else load_case(path_or_config)
    own_guidance = config.upper_stage.guidance
    config = with_closure_guidance(config, guidance)
    problem = closure_config(config, free_ascent=free_ascent)
    if start:
        problem = with_overrides(problem, dict(start))
    note = ""
    if reduced_applies(config, free_ascent):
        from .close_reduced import ReducedClosureFailed, close_reduced
        from .optimize import OptimizationInterrupted
        try:
            result, optimality = close_reduced(problem, out_dir, comm=comm, verbose=verbose)
        except OptimizationInterrupted as exc:  # what was found is written; the closure says so
            _record_interrupted(exc, out_dir)
            raise
        except ReducedClosureFailed as exc:
            note = (f"reduced-space closure not applicable ({exc}; after "
                    f"{getattr(exc, 'model_runs', 0)} model runs); the general optimizer path")
            if verbose:
                print(note, flush=True)
        else:
            return _closure_result(result, optimality, out_dir, config, own_guidance)
    if free_ascent and not start and reduced_applies(config):
        problem = _seeded(problem, config, comm)
    from .optimize import OptimizationInterrupted, optimize
    try:
        result = optimize(problem, out_dir, verbose=verbose, comm=comm)
    except OptimizationInterrupted as exc:  # what was found is written; the closure says so
        _record_interrupted(exc, out_dir)
        raise
    optimality = {"scheme": "optimizer", "optimal": True, "reason": ""}
    if result.summary.get("feasible", False) and not result.summary.get("error"):
        optimality = general_optimality(result, problem)
    if note:
        optimality["note"] = note
    return _closure_result(result, optimality, out_dir, config, own_guidance)


def _seeded(problem: CaseConfig, config: CaseConfig, comm) -> CaseConfig:
    """``problem`` started from the reduced-space closure of ``config`` with the ascent law
    held (a closed optimum: the freed ascent's optimizer starts feasible, so it can end no
    worse; from the case's own start SLSQP stopped at a kink, 7e-4 PMF above it)."""
    from .close_reduced import ReducedClosureFailed, close_reduced
    try:
        seed, _ = close_reduced(closure_config(config), None, comm=comm)
    except ReducedClosureFailed:
        return problem
    return with_overrides(problem, dict(seed.design))


def _closure_result(result, optimality: dict, out_dir, config: CaseConfig, own_guidance: str) -> ClosureResult:
    """The closure's verdict on an optimisation result (``optimality``: the record of the
    optimality conditions at its design), written into its summary; the report says when the
    guidance flown is not the case's own (``own_guidance``)."""
    summary = result.summary
    violation = float(summary.get("optimization", {}).get("worst_violation", float("inf")))
    feasible = bool(summary.get("feasible", False))
    name, margin = binding_requirement(summary)
    pmf = float(summary.get("upper_stage", {}).get("propellant_mass_fraction", float("nan")))
    # "closed" is an optimum: feasible *and* the optimality conditions hold there; a feasible
    # design where they fail is "not converged" (a false value in any closed map otherwise)
    status = ("closed" if optimality["optimal"] else "not converged") if feasible else "cannot close"
    # "cannot close" from an optimizer that stopped unconverged may still have a closed design
    # elsewhere: the optimizer's own verdict is kept beside the status
    summary["closure"] = {"status": status, "binding_requirement": name, "binding_margin": margin,
                          "worst_violation": violation, "propellant_mass_fraction": pmf,
                          "optimizer_converged": bool(result.success), "optimality": optimality}
    if out_dir is not None:
        from ..reporting.summary import write_summary
        write_summary(summary, Path(out_dir))
    why = {"closed": "", "cannot close": f"; binding requirement: {name} (margin {margin:+.4g})",
           "not converged": f"; the optimality conditions fail: {optimality['reason']}"}[status]
    lines = [result.report, "", f"Closure: {status}{why}"
             + ("" if result.success else " (the optimizer stopped unconverged)"),
             f"upper-stage propellant mass fraction {pmf:.5f}"]
    if config.upper_stage.guidance != own_guidance:  # say what was flown instead of the case's
        lines.append(f"upper-stage guidance {config.upper_stage.guidance!r} (the case's own is "
                     f"{own_guidance!r}; --guidance {own_guidance} closes with it)")
    return ClosureResult(status=status, binding_requirement=name, worst_violation=violation,
                         propellant_mass_fraction=pmf, optimization=result, report="\n".join(lines))


# The optimality test of a general-path closure (KKT at its design, driver-scaled: the
# objective over objective_ref = 1e-3 PMF, each variable over its range, each constraint over
# its ref). Active: within 1 % of its ref (100 m of downrange, 0.1 kg of propellant); on a
# bound: within 1e-6 of the range. Stationarity residual allowed: 1.0, i.e. 1e-3 PMF over a
# variable's whole range (a move of 1 % of it buys at most 1e-5 PMF); the central-difference
# noise of a scaled slope is ~0.2 (PMF noise ~1e-6 over a step of 0.6 % of the range).
ACTIVE_TOL = 0.01
BOUND_TOL = 1e-6
KKT_TOL = 1.0


def general_optimality(result, problem: CaseConfig) -> dict:
    """Whether the optimality conditions hold at the general path's design: the objective's
    gradient is a non-negative combination of the active constraints' and bounds' (SciPy's
    NNLS), to ``KKT_TOL``. One run and one gradient (the model's totals) at the design; its
    ``model_runs``: that run and the first-stage block's difference runs. The record names
    each free direction along which the PMF still falls."""
    import numpy as np
    from scipy.optimize import nnls

    from ..groups.mission import first_stage_fd_runs
    prob, driver = result.problem, result.problem.driver
    driver.on_evaluation = None  # the optimizer's history is complete
    _set_design(prob, problem, result.design)
    fd_before = first_stage_fd_runs(prob)  # (the run below is not one of them)
    prob.run_model()
    dvs, cons = list(driver.get_design_var_values()), list(driver.get_constraint_values())
    objective = next(iter(driver.get_objective_values()))
    jac = prob.compute_totals(of=[objective] + cons, wrt=dvs, return_format="array", driver_scaling=True)
    cols, active, labels = _active_columns(prob, problem, jac[1:], cons, dvs, result.design)
    g = jac[0]
    a = np.array(cols).T if cols else np.zeros((g.size, 0))
    lam = nnls(a, g)[0] if cols else np.zeros(0)
    residual = g - a @ lam
    record = {"scheme": "optimizer", "active": active, "stationarity_residual": float(np.max(np.abs(residual))),
              "tolerance": KKT_TOL, "model_runs": 1 + first_stage_fd_runs(prob) - fd_before, "optimal": True, "reason": ""}
    bad = [f"{labels[k]}: the PMF still falls along it (scaled slope {residual[k]:+.3g})"
           for k in np.argsort(-np.abs(residual)) if abs(residual[k]) > KKT_TOL]
    if bad:
        record.update(optimal=False, reason="; ".join(bad) + " with no requirement active or bound reached "
                      f"there (active: {', '.join(active) or 'none'})")
    return record


def _active_columns(prob, problem: CaseConfig, jac, cons, dvs, design: dict):
    """Columns grad h >= 0 (driver-scaled) of the active constraints and bounds, and their
    names. Margins from the case's own bounds over their ``ref`` (the driver's constraint
    scaling); a variable's bounds over its ``ref0``/``ref`` (the driver's design scaling)."""
    import numpy as np

    from .. import names
    from .optimize import constraint_specs
    cols, active = [], []
    specs = {names.variable(n): (n, lo, up, ref) for n, lo, up, ref in constraint_specs(problem)}
    for row, c in enumerate(cons):
        name, lo, up, ref = specs[c]
        v = float(prob.get_val(c, units=names.units(name))[0])
        if lo is not None and (v - lo) / ref <= ACTIVE_TOL:
            cols.append(jac[row]), active.append(name)
        if up is not None and (up - v) / ref <= ACTIVE_TOL:
            cols.append(-jac[row]), active.append(name)
    by_path = {}
    for dv in problem.optimize.design_variables:
        by_path.setdefault(names.variable(dv.name), []).append(dv)
    flat = [dv for n in dvs for dv in sorted(by_path[n], key=lambda d: names.item_index(d.name) or 0)]
    for j, dv in enumerate(flat):
        span = (dv.upper - dv.lower) if dv.ref == 0.0 else dv.ref
        e = np.zeros(jac.shape[1])
        e[j] = 1.0
        if (design[dv.name] - dv.lower) / span <= BOUND_TOL:
            cols.append(e), active.append(f"{dv.name} lower bound")
        if (dv.upper - design[dv.name]) / span <= BOUND_TOL:
            cols.append(-e), active.append(f"{dv.name} upper bound")
    return cols, active, [dv.name for dv in flat]


def _set_design(prob, problem: CaseConfig, design: dict) -> None:
    """Put the case-key design ``design`` into the optimisation problem's inputs."""
    from .. import names
    for key, value in design.items():
        path, units, index = names.variable(key), names.units(key), names.item_index(key)
        if index is None:
            prob.set_val(path, value, units=units)
        else:
            arr = prob.get_val(path, units=units).copy()
            arr[index] = value
            prob.set_val(path, arr, units=units)
