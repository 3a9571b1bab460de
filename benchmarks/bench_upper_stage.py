"""Median wall time of one baseline upper-stage simulation (section 3.2).

The baseline of cases/baseline.toml: vehicle-model masses and thrust, the staging state of
the model's own first-stage flight (computed once, not timed) and the case's steering.
Run: python benchmarks/bench_upper_stage.py [repeats]. Target < 0.1 s.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from tsto_mdo.case import load_case
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.groups.vehicle import build_vehicle_problem
from tsto_mdo.physics.propulsion import engine_performance
from tsto_mdo.trajectory.first_stage import simulate_first_stage
from tsto_mdo.trajectory.upper_stage import UpperStageInputs, simulate_upper_stage

CASE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


def main(repeats: int = 20) -> dict:
    config = load_case(CASE)
    staging = simulate_first_stage(first_stage_inputs_from_case(config)).staging
    vehicle = build_vehicle_problem(config)
    vehicle.run_model()
    thrust = engine_performance(config.upper_stage.engine).stage_thrust()
    inp = UpperStageInputs.from_case(config, staging, thrust,
                                     dry_mass=float(vehicle.get_val("upper_stage:dry_mass", units="kg")[0]))
    out = {}
    for keep in (False, True):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = simulate_upper_stage(inp, keep_history=keep)
            times.append(time.perf_counter() - t0)
        key = "with_history" if keep else "no_history"
        out[key] = {"median_s": statistics.median(times), "min_s": min(times),
                    "rhs_evaluations": res.rhs_evaluations}
        print(f"upper-stage baseline simulation ({key.replace('_', ' ')}): median "
              f"{out[key]['median_s'] * 1e3:.1f} ms (min {out[key]['min_s'] * 1e3:.1f} ms) over "
              f"{repeats} runs, {res.rhs_evaluations} rhs evaluations")
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
