"""`tsto optimize CASE`: minimise the upper-stage propellant fraction over the case's design variables.

The case's ``[optimize]`` table names the optimizer (``library`` / ``algorithm`` / ``options``,
see :mod:`tsto_mdo.drivers.optimizers`), the design variables (with bounds), the objective
and extra constraints; the mission constraints are always on: back on the runway
(downrange at landing <= 0) and the target orbit reached with propellant left >= 0,
plus the enabled ``[limits]``.

Derivatives: OpenMDAO's totals from the model's partials (``compute_totals``; the
mission's docstring, :mod:`tsto_mdo.groups.mission`, says where each comes from: analytic
or complex step in the vehicle, the self-steering upper stage's exact sensitivities), the
one finite-differenced block, aero + first-stage flight, stepped by ``optimize.fd_step``
(relative, default 1e-3) in the form ``optimize.fd_form``. The first-stage flight is
event-driven: its outputs are smooth between changes of the segment structure and carry
integrator noise of ~1e-7 relative, so a step of 1e-3 of its inputs keeps the noise in the
derivative near 1e-4 while staying local. (Before, the whole model was differenced per
design variable; measured on optimize_baseline, same optimum: see README's speed table.) Scaling: every design variable is mapped
to [0, 1] over its bounds (``ref0``/``ref`` = lower/upper) unless the case gives ``ref``;
constraints are scaled by their ``ref`` (10 km, 10 kg by default), the objective by
``objective_ref``.

One feasibility tolerance: the optimizer converges to within ``optimize.tolerance`` (in
``ref`` units) of its constraint bounds, so the bounds it is given are tightened by that
much (10 km x 1e-4 = 1 m short of the runway, 1 g of propellant left). The optimum is then
re-run through the ordinary path and checked as ``tsto run optimum.toml`` checks it; a run
is a success only if the optimizer converged *and* the optimum passes those checks. (The
model is not exactly a pure function of its inputs: the mass loop converges from the
previous state to ~1e-12, which the event-driven trajectories amplify to ~1 m of landing
downrange between repeated runs of one design, about the tightening. An optimum that lands
on the wrong side in its re-run is reported as not converged, never as a success.)

Every driver (:mod:`tsto_mdo.optimizer_drivers`) reports each evaluation, so all
of them get the same history CSV, convergence plot, failure count and best-feasible
selection (the model's last state may be a line-search or failed point).

Interrupted (Ctrl-C, i.e. SIGINT, or SIGTERM) while the optimizer runs, the run writes what
it has found -- ``summary.json`` of the best feasible design so far (or of the last design
evaluated, when none is feasible yet, marked as such), read from the model right after that
design's evaluation, with ``optimization.status = "interrupted"``, and the history CSV --
and raises :class:`OptimizationInterrupted`, whose message says where they are (the CLI
prints it and exits 130). The optimizer's SQLite record stays beside them.
"""
from __future__ import annotations

import contextlib
import signal
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import openmdao.api as om

from .. import names, registry
from ..case import CaseConfig, CaseError, dump_case, load_case, with_overrides
from ..groups.mission import Mission, first_stage_fd_runs, mission_names
from ..groups.vehicle import VEHICLE_KEYS
from ..optimizer_drivers import (
    BackoffScipyOptimizeDriver,
    BookkeepingPyOptSparseDriver,
    IpoptDriver,
)
from ..outdir import atomic_write, atomic_write_text
from ..reporting.mission_summary import FLIGHT_KEYS, LOAD_LIMIT_RTOL
from ..reporting.summary import format_table, write_summary
from ..registry import (COAST_FLOOR_MARGIN, CUTOFF_FLIGHT_PATH_ANGLE, DOWNRANGE_AT_LANDING, LIMITS, MAX_LOAD_FACTOR,
                        PROPELLANT_REMAINING, REENTRY_FLOOR_MARGIN, REQUIREMENTS)
from .optimizers import OptimizerChoice, resolve_optimizer

# name, lower, upper, ref, from the registry's requirements (tsto_mdo.registry.REQUIREMENTS).
# Burn 1 of the upper stage must end climbing (flight-path angle >= 0): then the coast rises
# straight to apogee, far from the 80 km floor below which the analysis fails (a cut-off
# while descending coasts round through a low perigee).
# Every name is a key path (tsto_mdo.names): design variables are case keys, the objective
# and the constraints summary keys.
UNTIGHTENED = (COAST_FLOOR_MARGIN,)


def _spec(key: str) -> tuple[str, float | None, float | None, float]:
    r = REQUIREMENTS[key]
    return r.key, r.lower, r.upper, r.ref


DEFAULT_CONSTRAINTS = tuple(_spec(k) for k in (DOWNRANGE_AT_LANDING, PROPELLANT_REMAINING, CUTOFF_FLIGHT_PATH_ANGLE))


def _unknown(what: str, name: str, allowed) -> CaseError:
    from ..case import nearest  # ranked by edit distance over the whole key path
    near = nearest(name, allowed)
    hint = f"; did you mean '{near}'?" if near else ""
    return CaseError(f"{what}: '{name}' is not a key path the model has{hint} "
                     f"(allowed: {', '.join(sorted(allowed))})")


def resolve_design_variable(name: str, config: CaseConfig, inputs: set[str]) -> tuple[str, str | None, int | None]:
    """A design variable (a case key path) -> (model input, units, list index or None).

    ``inputs``: the case keys (``[i]`` templates) that are model inputs of the case's Mission."""
    allowed = {p for p, *_ in names.case_leaves(config) if names.template(p) in inputs}
    if name not in allowed:
        if names.template(name) in inputs:  # a list entry the case does not have
            head = names.template(name).split("[i]")[0]
            count = len(names.case_value(config, head))
            raise CaseError(f"optimize.design_variables '{name}': the case has only {count} {head} entries")
        raise _unknown("optimize.design_variables", name, allowed)
    return names.variable(name), names.units(name), names.item_index(name)


def resolve_output(what: str, name: str, outputs: set[str]) -> tuple[str, str | None]:
    """An objective or constraint (a summary key path) -> (model output, units)."""
    if not registry.known(name) or names.variable(name) not in outputs:
        raise _unknown(what, name, {k for k in VEHICLE_KEYS + FLIGHT_KEYS if names.variable(k) in outputs})
    return names.variable(name), names.units(name)


@dataclass
class OptimizationResult:
    success: bool
    report: str
    summary: dict
    design: dict  # design-variable name -> optimum value (case-file units)
    history: list = field(default_factory=list)  # one dict per model evaluation
    wall_time: float = 0.0
    iterations: int | None = 0  # the optimizer's own count (None: it does not state one)
    evaluations: int = 0  # model evaluations the optimizer asked for (history rows)
    gradient_evaluations: int = 0
    model_runs: int = 0  # every run of the model, the finite-difference steps included
    failures: list = field(default_factory=list)
    message: str = ""  # why the run is not a success ("" if it is)
    problem: om.Problem | None = None
    optimum_case: Path | None = None


def _make_driver(choice: OptimizerChoice, out_dir: Path, fd_step: float = 1e-3):
    """The OpenMDAO driver of ``choice``; its output file (IPOPT.out, SLSQP.out) goes in out_dir."""
    a = choice.algorithm
    settings = dict(choice.settings)
    if a.library == "scipy":
        driver = BackoffScipyOptimizeDriver(optimizer=a.name, maxiter=settings.pop(a.max_iterations),
                                            tol=settings.pop(a.tolerance), disp=False)
    elif a.library == "ipopt":
        driver = IpoptDriver()
    else:
        driver = BookkeepingPyOptSparseDriver(optimizer=a.name)
    driver.opt_settings.update(settings)  # the rest (COBYLA's catol, the case's options)
    if a.output_file is not None:
        driver.opt_settings[a.output_file[0]] = str(out_dir / a.output_file[1])
    driver.fallback_step = fd_step  # in scaled design variables ([0, 1] over the bounds by default)
    driver.relative_fd_step = True  # the first-stage block's differences step rel_avg (a variable at 0: see the driver)
    return driver


def constraint_specs(config: CaseConfig) -> list[tuple[str, float | None, float | None, float]]:
    """(name, lower, upper, ref): the mission constraints, the load cap of a load-limited
    return, every ``[limits]`` entry that is set, the case's own."""
    specs = {name: (lo, up, ref) for name, lo, up, ref in DEFAULT_CONSTRAINTS}
    if config.upper_stage.guidance != "steps":
        # the guidance keeps the coast above the floor itself (its optimum may cut off
        # descending, through a perigee on the floor); what remains is the margin, < 0
        # only where no steering can keep it
        del specs[CUTOFF_FLIGHT_PATH_ANGLE]
        specs[COAST_FLOOR_MARGIN] = _spec(COAST_FLOOR_MARGIN)[1:]
    if config.trajectory.reentry.max_load_factor > 0 or config.trajectory.reentry.floor_altitude_km > 0:
        specs[REENTRY_FLOOR_MARGIN] = _spec(REENTRY_FLOOR_MARGIN)[1:]  # the load-limited dive clears the floor
    n_cap = config.trajectory.reentry.max_load_factor
    if n_cap > 0:  # the load-limited return's cap, on the whole flight's peak (its row's rule)
        specs[MAX_LOAD_FACTOR] = (None, n_cap * (1.0 + LOAD_LIMIT_RTOL), n_cap)
    for name, attr in LIMITS:
        limit = getattr(config.limits, attr)
        if limit > 0 and (name not in specs or limit < specs[name][1]):  # the tighter of two caps
            specs[name] = (None, limit, limit)
    for c in config.optimize.constraints:
        lo = None if c.lower == "none" else float(c.lower)
        up = None if c.upper == "none" else float(c.upper)
        if lo is None and up is None:
            raise CaseError(f"optimize.constraints '{c.name}': give lower and/or upper")
        specs[c.name] = (lo, up, c.ref)
    return [(n, *v) for n, v in specs.items()]


@dataclass(frozen=True)
class OptimizationPlan:
    """What ``[optimize]`` asks for, checked against the model's names without running it."""
    choice: OptimizerChoice
    design_variables: tuple  # (model input, units, indices or None, lower, upper, ref0, ref)
    objective: tuple[str, str | None]  # (model output, units)
    constraints: tuple  # (name, lower, upper, ref, model output, units)


def _checked_design_variable(dv, config: CaseConfig, inputs) -> tuple:
    """(model input, units, list index or None, ref0, ref) of one design variable, or CaseError."""
    path, units, index = resolve_design_variable(dv.name, config, inputs)
    steps = config.upper_stage.steering
    if path == "upper_stage:steering:end_flight_path_angle" and steps[index].end_flight_path_angle_deg == "none":
        raise CaseError(f"optimize.design_variables '{dv.name}': upper_stage.steering[{index}] "
                        "has no end_flight_path_angle_deg; give it a starting value in the case")
    for bound in (dv.lower, dv.upper):  # the optimizer may go anywhere in between
        try:
            with_overrides(config, {dv.name: bound})
        except (CaseError, ValueError) as exc:
            raise CaseError(f"optimize.design_variables '{dv.name}': bound {bound} is outside "
                            f"what the case allows ({exc})") from None
    ref0, ref = (dv.lower, dv.upper) if dv.ref == 0.0 else (0.0, dv.ref)
    return path, units, index, ref0, ref


def check_optimization(config: CaseConfig, choice: OptimizerChoice | None = None) -> OptimizationPlan:
    """The checked ``[optimize]`` table: optimizer (installed, option names and types), design
    variables (known, each once, bounds and ref), objective and constraints. Every problem is a
    CaseError (exit 2) before any model runs or any output is written; the model is only set
    up to ask it its names (:func:`mission_names`)."""
    opt = config.optimize
    choice = choice or resolve_optimizer(opt)
    if not opt.design_variables:
        raise CaseError("optimize.design_variables: the case names no design variables")
    names_seen = [dv.name for dv in opt.design_variables]
    for dv in opt.design_variables:  # what needs no model first
        if names_seen.count(dv.name) > 1:
            raise CaseError(f"optimize.design_variables '{dv.name}': listed twice (each design variable once)")
        if dv.lower >= dv.upper:
            raise CaseError(f"optimize.design_variables '{dv.name}': lower {dv.lower} >= upper {dv.upper}")
        if dv.ref < 0.0:  # the scaled bounds would swap (OpenMDAO refuses an upper bound below the lower)
            raise CaseError(f"optimize.design_variables '{dv.name}': ref = {dv.ref} must be > 0 "
                            "(or 0: scaled to [0, 1] over its bounds)")
    inputs, outputs = mission_names(config)
    objective = resolve_output("optimize.objective", opt.objective, outputs)
    constraints = tuple((name, lo, up, ref, *resolve_output("optimize.constraints", name, outputs))
                        for name, lo, up, ref in constraint_specs(config))
    plain, indexed = [], {}
    for dv in opt.design_variables:
        path, units, index, ref0, ref = _checked_design_variable(dv, config, inputs)
        if index is None:
            plain.append((path, units, None, dv.lower, dv.upper, ref0, ref))
        else:
            indexed.setdefault(path, []).append((index, dv, ref0, ref))
    for path, items in indexed.items():  # indexed variables: one design var with index arrays
        items.sort(key=lambda t: t[0])
        plain.append((path, names.units(items[0][1].name), [t[0] for t in items], [t[1].lower for t in items],
                      [t[1].upper for t in items], [t[2] for t in items], [t[3] for t in items]))
    return OptimizationPlan(choice=choice, design_variables=tuple(plain), objective=objective,
                            constraints=constraints)


def build_optimization_problem(config: CaseConfig, recorder_path: str | Path | None = None,
                               out_dir: str | Path | None = None,
                               choice: OptimizerChoice | None = None, comm=None,
                               plan: OptimizationPlan | None = None) -> om.Problem:
    """The Mission with the case's design variables, objective and constraints, and a driver.

    The case is checked first (:func:`check_optimization`, unless ``plan`` is that check's
    answer); the optimizer's output file goes in ``out_dir`` (a temporary folder if None).
    ``comm``: the problem's MPI communicator (a closed-DOE rank passes COMM_SELF)."""
    opt = config.optimize
    plan = plan or check_optimization(config, choice)
    choice = plan.choice
    out = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="tsto_optimize_"))
    out.mkdir(parents=True, exist_ok=True)
    fd = dict(method="fd", step=opt.fd_step, step_calc="rel_avg", form=opt.fd_form)
    prob = om.Problem(model=Mission(config=config, first_stage_fd=fd), reports=False,
                      **({"comm": comm} if comm else {}))
    model = prob.model
    prob.driver = _make_driver(choice, out, opt.fd_step)
    for path, units, indices, lower, upper, ref0, ref in plan.design_variables:
        model.add_design_var(path, indices=indices, lower=lower, upper=upper, units=units, ref0=ref0, ref=ref)
    obj_path, obj_units = plan.objective
    model.add_objective(obj_path, units=obj_units, ref=opt.objective_ref)
    for name, lo, up, ref, path, units in plan.constraints:
        # tightened by the optimizer's tolerance (module docstring), except the coast-floor
        # margin of a self-steering upper stage: its inner solve puts the coast on the floor
        # whenever the floor binds (margin 0 to 1e-6 m), so no outer step can buy slack there
        margin = 0.0 if name in UNTIGHTENED else choice.feasibility_tol
        model.add_constraint(path, lower=None if lo is None else lo + margin * ref,
                             upper=None if up is None else up - margin * ref, units=units, ref=ref)
    if recorder_path is not None:
        prob.driver.add_recorder(om.SqliteRecorder(str(recorder_path)))
        prob.driver.recording_options["includes"] = ["*"]
        prob.driver.recording_options["record_desvars"] = True
        prob.driver.recording_options["record_objectives"] = True
        prob.driver.recording_options["record_constraints"] = True
    prob.setup(check=False)
    return prob


class OptimizationInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM during the optimisation, after what was found was written
    (``summary``: the one written; ``paths``: file role -> path, empty without an output folder)."""

    def __init__(self, message: str, summary: dict, paths: dict):
        super().__init__(message)
        self.summary, self.paths = summary, paths


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Python runs next, as SIGINT raises KeyboardInterrupt."""


@contextlib.contextmanager
def _terminate_as_interrupt(enabled: bool):
    """SIGTERM handled as Ctrl-C for the block (the main thread only: signal handlers live there)."""
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise _Terminated("SIGTERM")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _design_values(prob: om.Problem, config: CaseConfig) -> dict:
    out = {}
    for dv in config.optimize.design_variables:
        v = prob.get_val(names.variable(dv.name), units=names.units(dv.name))
        index = names.item_index(dv.name)
        out[dv.name] = float(v[index] if index is not None else v[0])
    return out


def _worst_violation(prob: om.Problem, config: CaseConfig) -> float:
    """Largest constraint violation, each divided by its ref (0 when feasible)."""
    worst = 0.0
    for name, lo, up, ref in constraint_specs(config):
        v = float(prob.get_val(names.variable(name), units=names.units(name))[0])
        if lo is not None:
            worst = max(worst, (lo - v) / ref)
        if up is not None:
            worst = max(worst, (v - up) / ref)
    return worst


def _best_row(history: list[dict]) -> dict | None:
    """The best evaluated design's history row: lowest objective among the feasible ones (no
    constraint violated, by the case's own bounds), else the least infeasible. (The model's
    last state may be a line-search or failed point.)"""
    ok = [r for r in history if not r.get("failed")]
    if not ok:
        return None
    feasible = [r for r in ok if r["worst_violation"] <= 0.0]
    return min(feasible, key=lambda r: r["objective"]) if feasible else min(ok, key=lambda r: r["worst_violation"])


def _best_design(history: list[dict], config: CaseConfig) -> tuple[dict | None, float]:
    """The design variables and worst violation of :func:`_best_row` ((None, inf) if none)."""
    best = _best_row(history)
    if best is None:
        return None, float("inf")
    return {dv.name: best[dv.name] for dv in config.optimize.design_variables}, best["worst_violation"]


def print_evaluation(row: dict, failed: str | None = None) -> None:
    """The progress line of one model evaluation (``row``: a history row with ``time_s``)."""
    if failed:
        print(f"  eval {row['evaluation']:3d}  analysis failed: {failed}", flush=True)
    else:
        print(f"  eval {row['evaluation']:3d}  objective {row['objective']:.6f}  "
              f"worst constraint violation {row['worst_violation']:+.3e}  "
              f"t = {row['time_s']:6.1f} s", flush=True)


def _interrupted_row(history: list[dict]) -> tuple[dict | None, str]:
    """The design an interrupted run reports: the best feasible so far, else the last evaluated."""
    best = _best_row(history)
    if best is not None and best["worst_violation"] <= 0.0:
        return best, "best feasible design so far"
    last = next((r for r in reversed(history) if not r.get("failed")), None)
    return last, "last design evaluated (none feasible yet)"


class _Snapshots:
    """The run summary of the design an interrupted run reports (:func:`_interrupted_row`),
    read from the model right after that design's evaluation, so that no run is needed after
    the signal. Read only when the reported design changes (~40 ms of reading each)."""

    def __init__(self, config: CaseConfig):
        self.config, self.by_evaluation = config, {}

    def take(self, prob: om.Problem, history: list[dict]) -> None:
        from ..reporting.mission_summary import mission_summary
        row, _ = _interrupted_row(history)
        if row is history[-1]:  # else the reported design is an earlier one, already read
            self.by_evaluation = {row["evaluation"]: mission_summary(prob, self.config)}


def optimized_config(config: CaseConfig, design: dict) -> CaseConfig:
    """The case with the design variables at ``design`` (validated like any case)."""
    return with_overrides(config, dict(design))  # design-variable names are case keys


def optimize(path_or_config, out_dir: str | Path | None = None, *, verbose: bool = True,
             comm=None, plan: OptimizationPlan | None = None) -> OptimizationResult:
    """Run the case's optimisation; write the optimum's summary, plots, case file and history.

    ``out_dir`` None: nothing is written but the optimizer's own output file, which goes in
    a temporary folder. ``plan``: :func:`check_optimization` of the case, if already made."""
    from ..drivers.run_case import run_case
    config = path_or_config if isinstance(path_or_config, CaseConfig) else load_case(path_or_config)
    plan = plan or check_optimization(config)  # a bad [optimize] table: CaseError before anything runs or is written
    choice = plan.choice
    out = Path(out_dir) if out_dir is not None else None
    work = out if out is not None else Path(tempfile.mkdtemp(prefix="tsto_optimize_"))
    work.mkdir(parents=True, exist_ok=True)
    prob = build_optimization_problem(config, recorder_path=(out / "optimization.sql") if out else None,
                                      out_dir=work, comm=comm, plan=plan)
    history: list[dict] = []
    converged, wall = _run_driver(prob, config, choice, out, history, verbose)
    driver = prob.driver
    design, violation = _best_design(history, config)
    if design is None:  # nothing evaluated successfully after the start: keep the last point
        design, violation = _design_values(prob, config), _worst_violation(prob, config)
    iterations = _iterations(driver, choice, work)
    # the optimum as a case file of its own, re-run through the ordinary path and checked
    # as `tsto run optimum.toml` checks it
    best = optimized_config(config, design)
    result_case = None
    if out is not None:
        result_case = out / "optimum.toml"
        atomic_write_text(result_case, dump_case(best, header=(
            f"Optimum of case '{config.case.name}' found by tsto optimize "
            f"({choice.label}, {len(history)} evaluations, {wall:.1f} s).")))
    final = run_case(best, out, comm=comm)
    message = _message(driver, converged, final, best)
    record = _record(driver, choice, history, iterations, model_runs(prob, history), wall, violation,
                     design, message)
    summary = final.summary
    summary["optimization"] = record
    if out is not None:
        write_summary(summary, out)
        _write_history(history, out / "optimization_history.csv")
        from ..reporting.optimization_plots import plot_convergence
        plot_convergence(history, out / "convergence.png", title=f"{config.case.name} ({choice.label})")
    report = _report(final, record, choice, summary, config.optimize.objective)
    return OptimizationResult(success=record["success"], report=report,
                              summary=summary, design=design, history=history, wall_time=wall,
                              iterations=iterations, evaluations=len(history),
                              gradient_evaluations=driver.gradient_evaluations, model_runs=record["model_runs"],
                              failures=list(driver.failures), message=message, problem=prob,
                              optimum_case=result_case)


def _run_driver(prob, config: CaseConfig, choice, out: Path | None, history: list, verbose: bool):
    """Run the optimizer, one ``history`` row per evaluation: (converged, wall time [s]).
    Interrupted (SIGINT, SIGTERM): :func:`interrupted` writes what was found and raises."""
    snapshots = _Snapshots(config)
    t0 = time.perf_counter()
    obj_path, obj_units = names.variable(config.optimize.objective), names.units(config.optimize.objective)

    def on_evaluation(failed=None):
        row = {"evaluation": len(history) + 1, "time_s": time.perf_counter() - t0, "failed": failed}
        if failed is None:
            row["objective"] = float(prob.get_val(obj_path, units=obj_units)[0])
            row["worst_violation"] = _worst_violation(prob, config)
            row.update(_design_values(prob, config))
        history.append(row)
        if failed is None:
            snapshots.take(prob, history)
        if verbose:
            print_evaluation(row, failed)

    prob.driver.on_evaluation = on_evaluation
    if verbose:
        dvs = ", ".join(dv.name for dv in config.optimize.design_variables)
        print(f"tsto optimize {config.case.name}: {choice.label} over {dvs}", flush=True)
    try:
        with _terminate_as_interrupt(out is not None):
            converged = bool(prob.run_driver().success)  # (a stopped run: driver.aborted says why)
    except KeyboardInterrupt as exc:  # SIGINT or SIGTERM: write what was found, then stop
        raise interrupted(exc, out, config, choice.algorithm.library, choice.algorithm.name, history,
                          snapshots.by_evaluation, time.perf_counter() - t0) from None
    return converged, time.perf_counter() - t0


def model_runs(prob, history: list) -> int:
    """Every run of the model: the optimizer's evaluations, the driver's own differences
    (one-sided retakes, near-zero variables) and the runs of the first-stage block's finite
    differences inside the gradients (each counted as a run, though the vehicle and the
    upper stage are not re-run in them)."""
    return len(history) + prob.driver.fallback_runs + first_stage_fd_runs(prob)


def _message(driver, converged: bool, final, best: CaseConfig) -> str:
    """Why the run is not a success ("" if it is)."""
    from ..reporting.mission_summary import constraint_table
    failed_checks = [row["name"] for row in constraint_table(final.summary, best) if not row["passed"]]
    if final.error:
        failed_checks.append(f"the optimum cannot be analysed: {final.error}")
    if driver.aborted:
        return f"stopped: {driver.aborted}"
    if not converged:
        return "the optimizer did not converge" + (f" ({driver.message})" if getattr(driver, "message", "") else "")
    if failed_checks:
        return "did not converge: the optimum fails " + "; ".join(failed_checks)
    return ""


def _record(driver, choice, history, iterations, runs: int, wall: float, violation: float, design: dict,
            message: str) -> dict:
    """The summary's ``optimization`` table."""
    n_failed = len([r for r in history if r.get("failed")])
    return {"success": not message, "message": message, "driver": choice.algorithm.library,
            "algorithm": choice.algorithm.name, "iterations": iterations, "evaluations": len(history),
            "failed_evaluations": n_failed, "gradient_evaluations": driver.gradient_evaluations,
            "failed_gradients": len(driver.failures) - n_failed, "one_sided_gradients": driver.one_sided_gradients,
            "model_runs": runs, "wall_time_s": wall, "worst_violation": violation,
            "feasibility_tolerance": choice.feasibility_tol, "design": design}


def _report(final, record: dict, choice, summary: dict, objective: str) -> str:
    lines = [f"  {k:<40}{v:>14.6g}" for k, v in record["design"].items()]
    iterations = record["iterations"]
    return "\n\n".join([
        final.report,
        "Optimum design variables\n" + "-" * 56 + "\n" + "\n".join(lines),
        format_table("Optimisation", {"optimizer": choice.label, "success": record["success"],
                                      "iterations": "n/a" if iterations is None else iterations,
                                      "model evaluations": record["evaluations"],
                                      "failed evaluations": record["failed_evaluations"],
                                      "gradient evaluations": record["gradient_evaluations"],
                                      "of them one-sided (a side fails)": record["one_sided_gradients"],
                                      "model runs (with finite differences)": record["model_runs"],
                                      "worst constraint violation": record["worst_violation"],
                                      "wall time [s]": record["wall_time_s"],
                                      f"objective ({objective})": _summary_value(summary, objective)})]
        + ([f"Not a success: {record['message']}"] if record["message"] else []))


def interrupted(exc: KeyboardInterrupt, out: Path | None, config: CaseConfig, driver: str, algorithm: str,
                history: list[dict], summaries: dict, wall: float) -> OptimizationInterrupted:
    """Write summary.json of the design :func:`_interrupted_row` picks and the history CSV into
    ``out`` (nothing if None); the exception to raise, its message naming the files.
    ``driver``/``algorithm``: the optimizer's library and name; ``summaries``: evaluation ->
    that design's run summary (at least the one :func:`_interrupted_row` picks)."""
    how = "SIGTERM" if isinstance(exc, _Terminated) else "SIGINT (Ctrl-C)"
    row, which = _interrupted_row(history)
    if row is not None:
        summary = dict(summaries[row["evaluation"]])
        design = {dv.name: row[dv.name] for dv in config.optimize.design_variables}
    else:
        which = "no design evaluated yet"
        summary = {"case": config.case.name, "error": f"interrupted by {how} before any design was evaluated"}
        design = None
    summary["optimization"] = {
        "status": "interrupted", "success": False, "interrupted_by": how,
        "message": f"interrupted by {how} after {len(history)} evaluations: {which}",
        "reported_design": which, "reported_evaluation": None if row is None else row["evaluation"],
        "driver": driver, "algorithm": algorithm, "evaluations": len(history),
        "failed_evaluations": sum(1 for r in history if r.get("failed")), "wall_time_s": wall,
        "worst_violation": None if row is None else row["worst_violation"], "design": design}
    paths = {}
    if out is not None:
        paths["summary"] = write_summary(summary, out)
        paths["history"] = out / "optimization_history.csv"
        _write_history(history, paths["history"])
        if (out / "optimization.sql").is_file():
            paths["recorder"] = out / "optimization.sql"
    where = "".join(f"\n  {k + ':':<9} {v}" for k, v in paths.items())  # one line per file
    return OptimizationInterrupted(f"optimisation {summary['optimization']['message']}{where}", summary, paths)


def _iterations(driver, choice: OptimizerChoice, work: Path) -> int | None:
    """The optimizer's own iteration count."""
    if driver.iterations is not None:
        return driver.iterations
    return choice.iterations_from_output(work)


def _write_history(history: list[dict], path: Path) -> None:
    keys = list(dict.fromkeys(k for row in history for k in row))
    with atomic_write(path, "w") as fh:  # readers see the old file or the new one
        fh.write(",".join(keys) + "\n")
        for row in history:
            fh.write(",".join("" if row.get(k) is None else str(row.get(k)) for k in keys) + "\n")



def _summary_value(summary: dict, key: str) -> float:
    """The value of a summary key path in a run summary (NaN when the run did not compute it)."""
    node = summary
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return float("nan")
        node = node[part]
    return node
