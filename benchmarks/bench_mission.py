"""Wall time of the whole mission model and of the optimizer on optimize_baseline.toml.

Run: python benchmarks/bench_mission.py [repeats] [--no-opt]. Targets: mission warm < 0.5 s,
optimisation < 5 min on 2 cores.

- cold: a fresh problem (setup + first run, aero tables and CEA not yet cached in-process;
  the first problem of the process also pays the imports).
- warm: run_model again after an input change that keeps the geometry (staging angle), so
  the aero table cache is hit as in an optimizer's non-planform steps.
- warm, new planform: the span changed, so the aero tables are rebuilt.
- total derivatives: one compute_totals of the optimize_baseline problem (finite
  differences of the whole model, central, 6 design variables -> 12 evaluations).
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _median(f, repeats):
    times = []
    for i in range(repeats):
        t0 = time.perf_counter()
        f(i)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(repeats: int = 5, with_optimizer: bool = True) -> dict:
    from tsto_mdo.aero.tables import clear_cache
    from tsto_mdo.case import load_case
    from tsto_mdo.drivers.optimize import build_optimization_problem, optimize
    from tsto_mdo.groups.mission import build_mission_problem

    config = load_case(ROOT / "cases" / "baseline.toml")
    out = {}
    t0 = time.perf_counter()
    prob = build_mission_problem(config)
    prob.run_model()
    out["first_in_process_s"] = time.perf_counter() - t0

    def cold(_):
        clear_cache()
        p = build_mission_problem(config)
        p.run_model()
    out["cold_s"] = _median(cold, repeats)

    def warm(i):
        prob.set_val("trajectory:staging_flight_path_angle", 79.0 + 0.01 * (i + 1), units="deg")
        prob.run_model()
    out["warm_s"] = _median(warm, repeats)

    def warm_planform(i):
        prob.set_val("first_stage:wing:panels:span", [11.35 + 0.01 * (i + 1)], units="m")
        prob.run_model()
    out["warm_new_planform_s"] = _median(warm_planform, repeats)

    opt_config = load_case(ROOT / "cases" / "optimize_baseline.toml")
    op = build_optimization_problem(opt_config)
    op.run_model()
    t0 = time.perf_counter()
    op.compute_totals()
    out["total_derivatives_s"] = time.perf_counter() - t0

    print(f"mission, first in process (imports, CEA, setup) : {out['first_in_process_s']:7.3f} s")
    print(f"mission cold (new problem, caches cleared)      : {out['cold_s']:7.3f} s  (median of {repeats})")
    print(f"mission warm (same planform)                    : {out['warm_s']:7.3f} s")
    print(f"mission warm (new planform: aero rebuilt)       : {out['warm_new_planform_s']:7.3f} s")
    print(f"total derivatives (FD, 6 design variables)      : {out['total_derivatives_s']:7.3f} s")
    if with_optimizer:
        res = optimize(opt_config, None, verbose=False)
        out.update({"optimizer_wall_s": res.wall_time, "optimizer_iterations": res.iterations,
                    "optimizer_evaluations": res.evaluations, "optimizer_success": res.success,
                    "optimum_upper_stage_propellant_fraction":
                        res.summary["upper_stage"]["propellant_mass_fraction"]})
        print(f"optimize_baseline (SLSQP)                       : {res.wall_time:7.1f} s, "
              f"{res.iterations} iterations, {res.evaluations} model evaluations, "
              f"success {res.success}, upper-stage propellant fraction "
              f"{out['optimum_upper_stage_propellant_fraction']:.4f}")
    return out


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(int(args[0]) if args else 5, with_optimizer="--no-opt" not in sys.argv)
