"""Median wall time of one baseline upper-stage flight (section 3.2) in each guidance mode.

The baseline of cases/baseline.toml: vehicle-model masses and thrust, the staging state of
the model's own first-stage flight (computed once, not timed).

- "steps": the case's angle-of-attack steps, one flight (target < 0.1 s).
- "optimal": the linear-tangent law solved for the staging state
  (tsto_mdo/trajectory/upper_stage_guidance.py), cold (no start) and warm: started from
  the solution at a staging state 1 m/s slower, as an optimizer or finite-difference step
  of the outer model does (target <= 0.1 s warm), and from the solution at the same state.
- "dymos": one optimal-control solve, if tsto_mdo.trajectory.upper_stage_dymos and dymos
  are installed.

Run: python benchmarks/bench_upper_stage.py [repeats].
"""
from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from pathlib import Path

from tsto_mdo.case import CaseError, load_case
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.groups.vehicle import build_vehicle_problem
from tsto_mdo.physics.propulsion import engine_performance
from tsto_mdo.trajectory.first_stage import simulate_first_stage
from tsto_mdo.trajectory.upper_stage import UpperStageInputs, simulate_upper_stage

CASE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


def _time(fn, repeats):
    times, res = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = fn()
        times.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(times), "min_s": min(times)}, res


def main(repeats: int = 20) -> dict:
    config = load_case(CASE)
    staging = simulate_first_stage(first_stage_inputs_from_case(config)).staging
    vehicle = build_vehicle_problem(config)
    vehicle.run_model()
    thrust = engine_performance(config.upper_stage.engine).stage_thrust()
    inp = UpperStageInputs.from_case(config, staging, thrust,
                                     dry_mass=float(vehicle.get_val("upper_stage:dry_mass", units="kg")[0]))
    out = {}

    def report(key, label, stats, res, extra=""):
        out[key] = {**stats, "propellant_remaining_kg": res.propellant_remaining,
                    "rhs_evaluations": res.rhs_evaluations, "flights": res.guidance_flights}
        print(f"{label:<44}: median {stats['median_s'] * 1e3:7.1f} ms (min {stats['min_s'] * 1e3:6.1f} ms), "
              f"{res.propellant_remaining:7.2f} kg left{extra}")

    for keep in (False, True):
        stats, res = _time(lambda: simulate_upper_stage(inp, keep_history=keep), repeats)
        report(f"steps_{'with' if keep else 'no'}_history", f"steps, {'with' if keep else 'no'} history",
               stats, res, f", {res.rhs_evaluations} rhs evaluations")

    opt = dataclasses.replace(inp, guidance="optimal", steering_aoa=(), steering_duration=(),
                              steering_end_gamma=())
    slower = dataclasses.replace(opt, staging=dataclasses.replace(staging, velocity=staging.velocity - 1.0))
    stats, res = _time(lambda: simulate_upper_stage(opt, keep_history=False), max(3, repeats // 5))
    report("optimal_cold", "optimal, cold (grid + SLSQP + Newton)", stats, res, f", {res.guidance_flights} flights")
    warm_near = simulate_upper_stage(slower, keep_history=False).guidance_warm_start
    stats, res = _time(lambda: simulate_upper_stage(opt, keep_history=False, warm_start=warm_near), repeats)
    report("optimal_warm", "optimal, warm from staging -1 m/s", stats, res, f", {res.guidance_flights} flights")
    warm_same = res.guidance_warm_start
    stats, res = _time(lambda: simulate_upper_stage(opt, keep_history=False, warm_start=warm_same), repeats)
    report("optimal_warm_same_state", "optimal, warm from the same state", stats, res,
           f", {res.guidance_flights} flights")

    dymos = dataclasses.replace(opt, guidance="dymos")
    try:
        stats, res = _time(lambda: simulate_upper_stage(dymos, keep_history=False), 1)
        report("dymos", "dymos, one solve", stats, res)
    except CaseError as exc:
        print(f"dymos: not run ({exc})")
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
