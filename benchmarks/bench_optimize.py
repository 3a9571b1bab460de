"""optimize_baseline.toml with every optimizer installed here, side by side.

Run: python benchmarks/bench_optimize.py [driver ...]   (default: all available of
scipy-SLSQP, pyoptsparse-SLSQP, pyoptsparse-IPOPT, ipopt). Each run writes to
out/bench_optimize/<driver>/. Columns: the optimizer's own iteration count, the model
evaluations it asked for (history rows; failed ones in brackets), its gradients, every model
run including the finite-difference steps (central, 6 variables: 12 per gradient), the final
upper-stage propellant fraction of the optimum re-run through `tsto run`, whether it passes
the strict checks, the wall time (one process, run after run; the first pays imports) and
the machine's 1-minute load average at the end of the run (wall times follow the load).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DRIVERS = {"scipy-SLSQP": ("scipy", "SLSQP"), "pyoptsparse-SLSQP": ("pyoptsparse", "SLSQP"),
           "pyoptsparse-IPOPT": ("pyoptsparse", "IPOPT"), "ipopt": ("ipopt", "")}


def main(names=None) -> list[dict]:
    from tsto_mdo.case import CaseError, load_case, with_overrides
    from tsto_mdo.drivers.optimize import optimize
    from tsto_mdo.drivers.optimizers import resolve_optimizer

    base = load_case(ROOT / "cases" / "optimize_baseline.toml")
    rows = []
    for name in names or DRIVERS:
        driver, algorithm = DRIVERS[name]
        config = with_overrides(base, {"optimize.library": driver, "optimize.algorithm": algorithm})
        try:
            resolve_optimizer(config.optimize)
        except CaseError as exc:
            print(f"{name}: skipped ({exc})", flush=True)
            continue
        res = optimize(config, ROOT / "out" / "bench_optimize" / name, verbose=False)
        n_failed = sum(1 for r in res.history if r["failed"])
        row = {"driver": name, "iterations": res.iterations, "evaluations": res.evaluations, "failed": n_failed,
               "gradients": res.gradient_evaluations, "model_runs": res.model_runs,
               "pmf": res.summary["upper_stage"]["propellant_mass_fraction"], "success": res.success,
               "wall_s": res.wall_time, "load": os.getloadavg()[0]}
        rows.append(row)
        print(f"{name:<18} {row['iterations']!s:>4} it  {row['evaluations']:3d} ({n_failed}) evals  "
              f"{row['gradients']:3d} grads  {row['model_runs']:4d} runs  PMF {row['pmf']:.6f}  "
              f"{'ok ' if row['success'] else 'NOT'}  {row['wall_s']:6.1f} s  (load {row['load']:.1f})", flush=True)
    return rows


if __name__ == "__main__":
    main(sys.argv[1:] or None)
