"""`tsto optimize` of optimize_baseline (SciPy SLSQP) in this checkout and an older one, side
by side in one run: each in its own subprocess (its own PYTHONPATH, the disk polar cache
off so that every lattice solve counts), old and new alternating ``--rounds`` times so that
both see the same load. Per side: wall time, the optimizer's iterations, evaluations and
gradients, model runs (full runs and finite-difference runs, counted by the wrappers of
bench_close.py, the same in both checkouts), AVL Mach solves, the optimum's PMF; then the
ratios.

    git -C <repo> worktree add --detach <old> <commit>   # e.g. the commit before the totals
    python benchmarks/bench_optimize_side_by_side.py --old <old> [--rounds 1]

State the machine's load with the figures (printed before and after).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def worker() -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_close

    from tsto_mdo.aero import polar_cache
    from tsto_mdo.drivers.optimize import optimize
    counts = bench_close._counters()
    t0 = time.perf_counter()
    res = optimize(ROOT / "cases" / "optimize_baseline.toml", None, verbose=False)
    return {**counts, "wall_s": time.perf_counter() - t0, "success": res.success,
            "pmf": res.summary["upper_stage"]["propellant_mass_fraction"], "iterations": res.iterations,
            "evaluations": res.evaluations, "gradients": res.gradient_evaluations,
            "avl_mach_solves": polar_cache.stats()["solved"], "design": res.design}


def _measure(tree: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "TSTO_AERO_CACHE": "off"}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--root", str(tree)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(tree), check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode or not lines:
        raise RuntimeError(f"{tree}: the measurement failed:\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1])


def main() -> None:
    global ROOT
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, required=False)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--root", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        ROOT = args.root
        print(json.dumps(worker()))
        return
    print(f"load before: {os.getloadavg()[0]:.2f} (1-min average) on {os.cpu_count()} cores")
    runs = {"new": [], "old": []}
    for _ in range(args.rounds):
        runs["new"].append(_measure(ROOT))
        if args.old:
            runs["old"].append(_measure(args.old.resolve()))
    for side, rs in runs.items():
        for m in rs:
            print(f"{side}: {m['wall_s']:6.1f} s, {m['iterations']} iterations, {m['evaluations']} evaluations, "
                  f"{m['gradients']} gradients, {m['model_runs']} model runs ({m['full_runs']} full + "
                  f"{m['fd_runs']} first-stage runs in differences; upper stage {m.get('upper_stage_fd_runs', 0)} in "
                  f"differences), {m['avl_mach_solves']} AVL Mach solves, "
                  f"PMF {m['pmf']:.7f}, {'success' if m['success'] else 'NOT a success'}")
    if runs["old"]:
        o, n = (statistics.median(m["wall_s"] for m in runs[k]) for k in ("old", "new"))
        print(f"ratio old/new (median wall): {o / n:.2f}x; PMF new - old "
              f"{runs['new'][-1]['pmf'] - runs['old'][-1]['pmf']:+.2e}")
    print(f"load after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
