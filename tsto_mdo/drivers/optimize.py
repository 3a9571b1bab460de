"""`tsto optimize CASE`: minimise the upper-stage propellant fraction over the case's design variables.

The case's ``[optimize]`` table names the design variables (with bounds), the objective
and extra constraints; the mission constraints are always on: back on the runway
(downrange at landing <= 0) and the target orbit reached with propellant left >= 0,
plus the enabled ``[limits]``.

Derivatives: finite differences of the whole model per design variable
(``approx_totals``), forward, with a relative step ``optimize.fd_step`` (default 1e-3).
The trajectories are event-driven: their outputs are smooth between changes of the
segment structure and carry integrator noise of ~1e-7 relative, so a step of 1e-3 of
the variable (0.08 deg of staging angle, 30 kg of propellant) keeps the noise in the
derivative near 1e-4 while staying local. Scaling: every design variable is mapped
to [0, 1] over its bounds (``ref0``/``ref`` = lower/upper) unless the case gives ``ref``;
constraints are scaled by their ``ref`` (10 km, 10 kg by default), the objective by
``objective_ref``.

Failed evaluations: an ``om.AnalysisError`` in the model is not fatal. The SLSQP driver
used here returns a penalised objective and the last feasible constraint values, so
the line search backs off; pyOptSparse's drivers do the same natively (fail flag).
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import openmdao.api as om

from ..case import CaseConfig, CaseError, dump_case, load_case, with_overrides
from ..groups.mission import CONSTRAINTS, LIMITS, OBJECTIVES, Mission, resolve_design_variable
from ..reporting.summary import format_table, write_summary

# name, lower, upper, ref. Burn 1 of the upper stage must end climbing (flight-path angle
# >= 0): then the coast rises straight to apogee, far from the 80 km floor below which the
# analysis fails (a cut-off while descending coasts round through a low perigee).
DEFAULT_CONSTRAINTS = (("downrange_at_landing_km", None, 0.0, 10.0),
                       ("propellant_remaining_kg", 0.0, None, 10.0),
                       ("upper_stage_cutoff_flight_path_angle_deg", 0.0, None, 5.0))


@dataclass
class OptimizationResult:
    success: bool
    report: str
    summary: dict
    design: dict  # design-variable name -> optimum value (case-file units)
    history: list = field(default_factory=list)  # one dict per model evaluation
    wall_time: float = 0.0
    iterations: int = 0
    evaluations: int = 0
    failures: list = field(default_factory=list)
    problem: om.Problem | None = None
    optimum_case: Path | None = None


class BackoffScipyOptimizeDriver(om.ScipyOptimizeDriver):
    """ScipyOptimizeDriver that treats an AnalysisError as a bad point instead of aborting.

    The objective of a failed point is the last good one plus a penalty and its
    constraints the last good values, so SLSQP's line search shortens the step; a failed
    gradient falls back to the last good gradient. A failure at the start point aborts.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._last_good = None
        self.failures: list[str] = []
        self.on_evaluation = None  # callback(failed=None | message) after each model evaluation

    def _pop_analysis_error(self) -> str | None:
        if self._exc_info is not None and issubclass(self._exc_info[0], om.AnalysisError):
            msg = str(self._exc_info[1])
            self._exc_info = None
            self.failures.append(msg)
            return msg
        return None

    def _objfunc(self, x_new):
        f = super()._objfunc(x_new)
        msg = self._pop_analysis_error()
        if msg is not None:
            if self._last_good is None:
                raise om.AnalysisError(f"the starting design cannot be analysed: {msg}")
            f_good, cons = self._last_good
            self._con_cache = {k: v.copy() for k, v in cons.items()}
            f = f_good + 1.0 + abs(f_good)
        else:
            self._last_good = (np.array(f, copy=True), {k: np.array(v, copy=True) for k, v in self._con_cache.items()})
        if self.on_evaluation is not None:
            self.on_evaluation(failed=msg)
        return f

    def _gradfunc(self, x_new):
        grad = super()._gradfunc(x_new)
        if self._pop_analysis_error() is not None:
            if self._grad_cache is None:
                raise om.AnalysisError("the first gradient evaluation failed: " + self.failures[-1])
            return self._grad_cache[0, :]
        return grad


def _make_driver(config: CaseConfig):
    opt = config.optimize
    if opt.driver in ("slsqp", "cobyla"):
        driver = BackoffScipyOptimizeDriver(optimizer=opt.driver.upper(), maxiter=opt.max_iterations,
                                            tol=opt.tolerance, disp=False)
        return driver
    try:
        import pyoptsparse  # noqa: F401
    except ImportError:
        raise CaseError(
            f"optimize.driver = '{opt.driver}' needs pyOptSparse, which is not installed here "
            "(install it from https://github.com/mdolab/pyoptsparse, or use driver = \"slsqp\")") from None
    driver = om.pyOptSparseDriver(optimizer=opt.driver.upper(), print_results=False)
    if opt.driver == "ipopt":
        driver.opt_settings.update({"max_iter": opt.max_iterations, "tol": opt.tolerance,
                                    "print_level": 0})
    else:
        driver.opt_settings.update({"Major iterations limit": opt.max_iterations,
                                    "Major optimality tolerance": opt.tolerance})
    return driver


def constraint_specs(config: CaseConfig) -> list[tuple[str, float | None, float | None, float]]:
    """(name, lower, upper, ref): the mission constraints, enabled limits, the case's own."""
    specs = {name: (lo, up, ref) for name, lo, up, ref in DEFAULT_CONSTRAINTS}
    if config.upper_stage.guidance != "steps":
        # the guidance keeps the coast above the floor itself (its optimum may cut off
        # descending, through a perigee on the floor); what remains is the margin, < 0
        # only where no steering can keep it
        del specs["upper_stage_cutoff_flight_path_angle_deg"]
        specs["upper_stage_coast_floor_margin_km"] = (0.0, None, 1.0)
    for name, attr in LIMITS:
        limit = getattr(config.limits, attr)
        if limit > 0:
            specs[name] = (None, limit, limit)
    for c in config.optimize.constraints:
        if c.name not in CONSTRAINTS:
            raise CaseError(f"optimize.constraints: unknown name '{c.name}'; allowed: {', '.join(CONSTRAINTS)}")
        lo = None if c.lower == "none" else float(c.lower)
        up = None if c.upper == "none" else float(c.upper)
        if lo is None and up is None:
            raise CaseError(f"optimize.constraints '{c.name}': give lower and/or upper")
        specs[c.name] = (lo, up, c.ref)
    return [(n, *v) for n, v in specs.items()]


def build_optimization_problem(config: CaseConfig, recorder_path: str | Path | None = None) -> om.Problem:
    """The Mission with the case's design variables, objective and constraints, and a driver."""
    opt = config.optimize
    if not opt.design_variables:
        raise CaseError("optimize.design_variables: the case names no design variables")
    if opt.objective not in OBJECTIVES:
        raise CaseError(f"optimize.objective = '{opt.objective}': allowed {', '.join(OBJECTIVES)}")
    prob = om.Problem(model=Mission(config=config), reports=False)
    model = prob.model
    prob.driver = _make_driver(config)
    seen: dict[str, list[int]] = {}
    for dv in opt.design_variables:
        path, units, index, key = resolve_design_variable(dv.name)
        steps = config.upper_stage.steering
        if path.startswith("upper_stage:steering_") and index >= len(steps):
            raise CaseError(f"optimize.design_variables '{dv.name}': the case has only "
                            f"{len(steps)} upper_stage.steering steps")
        if path == "upper_stage:steering_end_gamma" and steps[index].end_flight_path_angle_deg == "none":
            raise CaseError(f"optimize.design_variables '{dv.name}': upper_stage.steering[{index}] "
                            "has no end_flight_path_angle_deg; give it a starting value in the case")
        if dv.lower >= dv.upper:
            raise CaseError(f"optimize.design_variables '{dv.name}': lower {dv.lower} >= upper {dv.upper}")
        for bound in (dv.lower, dv.upper):  # the optimizer may go anywhere in between
            try:
                with_overrides(config, {key: bound})
            except (CaseError, ValueError) as exc:
                raise CaseError(f"optimize.design_variables '{dv.name}': bound {bound} is outside "
                                f"what the case allows ({exc})") from None
        ref0, ref = (dv.lower, dv.upper) if dv.ref == 0.0 else (0.0, dv.ref)
        if index is None:
            model.add_design_var(path, lower=dv.lower, upper=dv.upper, units=units, ref0=ref0, ref=ref)
        else:
            seen.setdefault(path, []).append((index, dv, ref0, ref))
    for path, items in seen.items():  # indexed variables: one design var with index arrays
        items.sort(key=lambda t: t[0])
        idx = [t[0] for t in items]
        model.add_design_var(path, indices=idx, lower=[t[1].lower for t in items],
                             upper=[t[1].upper for t in items],
                             units=resolve_design_variable(items[0][1].name)[1],
                             ref0=[t[2] for t in items], ref=[t[3] for t in items])
    obj_path, obj_units = OBJECTIVES[opt.objective]
    model.add_objective(obj_path, units=obj_units, ref=opt.objective_ref)
    for name, lo, up, ref in constraint_specs(config):
        path, units = CONSTRAINTS[name]
        model.add_constraint(path, lower=lo, upper=up, units=units, ref=ref)
    model.approx_totals(method="fd", step=opt.fd_step, step_calc="rel_avg", form=opt.fd_form)
    if recorder_path is not None:
        prob.driver.add_recorder(om.SqliteRecorder(str(recorder_path)))
        prob.driver.recording_options["includes"] = ["*"]
        prob.driver.recording_options["record_desvars"] = True
        prob.driver.recording_options["record_objectives"] = True
        prob.driver.recording_options["record_constraints"] = True
    prob.setup(check=False)
    return prob


def _design_values(prob: om.Problem, config: CaseConfig) -> dict:
    out = {}
    for dv in config.optimize.design_variables:
        path, units, index, key = resolve_design_variable(dv.name)
        v = prob.get_val(path, units=units)
        out[dv.name] = float(v[index] if index is not None else v[0])
    return out


def _worst_violation(prob: om.Problem, config: CaseConfig) -> float:
    """Largest constraint violation, each divided by its ref (0 when feasible)."""
    worst = 0.0
    for name, lo, up, ref in constraint_specs(config):
        path, units = CONSTRAINTS[name]
        v = float(prob.get_val(path, units=units)[0])
        if lo is not None:
            worst = max(worst, (lo - v) / ref)
        if up is not None:
            worst = max(worst, (v - up) / ref)
    return worst


FEASIBILITY_TOL = 1e-3  # worst scaled constraint violation taken as feasible


def _best_design(history: list[dict], config: CaseConfig) -> tuple[dict | None, float]:
    """The best evaluated design: lowest objective among the feasible ones, else the least
    infeasible. (The model's last state may be a line-search or failed point.)"""
    ok = [r for r in history if not r.get("failed")]
    if not ok:
        return None, float("inf")
    feasible = [r for r in ok if r["worst_violation"] <= FEASIBILITY_TOL]
    best = min(feasible, key=lambda r: r["objective"]) if feasible else min(ok, key=lambda r: r["worst_violation"])
    return {dv.name: best[dv.name] for dv in config.optimize.design_variables}, best["worst_violation"]


def optimized_config(config: CaseConfig, design: dict) -> CaseConfig:
    """The case with the design variables at ``design`` (validated like any case)."""
    keys = {resolve_design_variable(name)[3]: value for name, value in design.items()}
    return with_overrides(config, keys)


def optimize(path_or_config, out_dir: str | Path | None = None, *, verbose: bool = True) -> OptimizationResult:
    """Run the case's optimisation; write the optimum's summary, plots, case file and history."""
    from ..drivers.run_case import run_case
    config = path_or_config if isinstance(path_or_config, CaseConfig) else load_case(path_or_config)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    prob = build_optimization_problem(config, recorder_path=(out / "optimization.sql") if out else None)
    history: list[dict] = []
    t0 = time.perf_counter()
    obj_path, obj_units = OBJECTIVES[config.optimize.objective]

    def on_evaluation(failed=None):
        row = {"evaluation": len(history) + 1, "time_s": time.perf_counter() - t0, "failed": failed}
        if failed is None:
            row["objective"] = float(prob.get_val(obj_path, units=obj_units)[0])
            row["worst_violation"] = _worst_violation(prob, config)
            row.update(_design_values(prob, config))
        history.append(row)
        if verbose:
            if failed:
                print(f"  eval {row['evaluation']:3d}  analysis failed: {failed}", flush=True)
            else:
                print(f"  eval {row['evaluation']:3d}  objective {row['objective']:.6f}  "
                      f"worst constraint violation {row['worst_violation']:+.3e}  "
                      f"t = {row['time_s']:6.1f} s", flush=True)

    driver = prob.driver
    if isinstance(driver, BackoffScipyOptimizeDriver):
        driver.on_evaluation = on_evaluation
    if verbose:
        names = ", ".join(dv.name for dv in config.optimize.design_variables)
        print(f"tsto optimize {config.case.name}: {config.optimize.driver.upper()} over {names}", flush=True)
    driver_result = prob.run_driver()
    wall = time.perf_counter() - t0
    design, violation = _best_design(history, config)
    if design is None:  # nothing evaluated successfully after the start: keep the last point
        design, violation = _design_values(prob, config), _worst_violation(prob, config)
    success = bool(driver_result.success) and violation <= FEASIBILITY_TOL
    iterations = int(getattr(getattr(driver, "_scipy_optimize_result", None), "nit", driver.iter_count))

    # the optimum as a case file of its own, re-run through the ordinary path
    best = optimized_config(config, design)
    result_case = None
    summary: dict = {}
    if out is not None:
        result_case = out / "optimum.toml"
        result_case.write_text(dump_case(best, header=(
            f"Optimum of case '{config.case.name}' found by tsto optimize "
            f"({config.optimize.driver.upper()}, {len(history)} evaluations, {wall:.1f} s).")))
    final = run_case(best, out)
    summary = final.summary
    summary["optimization"] = {"success": success, "driver": config.optimize.driver, "iterations": iterations,
                               "evaluations": len(history), "failed_evaluations": len(getattr(driver, "failures", [])),
                               "wall_time_s": wall, "worst_violation": violation, "design": design}
    if out is not None:
        write_summary(summary, out)
        _write_history(history, out / "optimization_history.csv")
        from ..reporting.optimization_plots import plot_convergence
        plot_convergence(history, out / "convergence.png", title=config.case.name)
    lines = [f"  {k:<40}{v:>14.6g}" for k, v in design.items()]
    report = "\n\n".join([
        final.report,
        "Optimum design variables\n" + "-" * 56 + "\n" + "\n".join(lines),
        format_table("Optimisation", {"success": success, "iterations": iterations,
                                      "model evaluations": len(history),
                                      "failed evaluations": len(getattr(driver, "failures", [])),
                                      "worst constraint violation": violation, "wall time [s]": wall,
                                      "objective": summary.get("upper_stage", {}).get("propellant_mass_fraction",
                                                                                      float("nan"))})])
    return OptimizationResult(success=success, report=report, summary=summary, design=design, history=history,
                              wall_time=wall, iterations=iterations, evaluations=len(history),
                              failures=list(getattr(driver, "failures", [])), problem=prob,
                              optimum_case=result_case)


def _write_history(history: list[dict], path: Path) -> None:
    keys = list(dict.fromkeys(k for row in history for k in row))
    with path.open("w") as fh:
        fh.write(",".join(keys) + "\n")
        for row in history:
            fh.write(",".join("" if row.get(k) is None else str(row.get(k)) for k in keys) + "\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Optimise one tsto-mdo case")
    parser.add_argument("case")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    from ..cli import main as cli_main
    return cli_main(["optimize", args.case] + (["--out", args.out] if args.out else []))


if __name__ == "__main__":
    sys.exit(main())
