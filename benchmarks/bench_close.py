"""Closing designs: `tsto close` of the baseline with the self-steering upper stage, today's
code against an older checkout, side by side in one run on the same machine, each in its own
subprocess (its own PYTHONPATH, the disk polar cache off so that every lattice solve counts):
wall time, model runs, of them finite-difference runs, upper-stage guidance flights, AVL
Mach solves, the closed PMF; then the ratios. Optionally (``--sweep``) a 16-point closed
planform sweep (4 spans x 4 LE sweeps, ``each_case = "close_guided"``), serial, in closed
points per minute, for both.

    git -C <repo> worktree add <old> <commit>      # the code to compare against
    python benchmarks/bench_close.py --old <old> [--case CASE] [--sweep]

State the machine's load with the figures (``uptime``): the two closures run one after the
other, so a load that changes between them biases the ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SWEEP = f"""extends = "{(ROOT / 'cases' / 'baseline.toml').as_posix()}"
[case]
name = "bench_closed_planform"
[doe]
generator = "full_factorial"
each_case = "close_guided"
[[doe.factors]]
name = "first_stage.wing.panels[0].span_m"
levels = 4
lower = 10.0
upper = 13.0
[[doe.factors]]
name = "first_stage.wing.panels[0].le_sweep_deg"
levels = 4
lower = 40
upper = 52
"""


def _counters() -> dict:
    """Count the runs by wrapping the trajectory components' compute and the upper stage's
    flight (the same in both checkouts): full model runs (upper-stage trajectory evaluations
    outside finite differences: the model's last discipline), finite-difference runs (the
    first-stage trajectory evaluated inside finite differences: of the whole model before,
    of the first-stage block inside the model's totals now), and the guidance flights.
    ``model_runs`` = full + finite-difference runs; ``upper_stage_fd_runs``: upper-stage
    evaluations inside differences (of the whole model, or its own partials' with steps)."""
    from tsto_mdo.components import first_stage_trajectory as fst
    from tsto_mdo.components import upper_stage_trajectory as ust
    counts = {"model_runs": 0, "full_runs": 0, "fd_runs": 0, "upper_stage_fd_runs": 0, "guidance_flights": 0}
    compute, fs_compute, simulate = (ust.UpperStageTrajectory.compute, fst.FirstStageTrajectoryComp.compute,
                                     ust.simulate_upper_stage)

    def counted(self, inputs, outputs):
        compute(self, inputs, outputs)
        if not self.under_approx:
            counts["full_runs"] += 1
            counts["model_runs"] += 1
        else:  # inside differences: of the whole model, or of the component's own partials
            counts["upper_stage_fd_runs"] += 1

    def fs_counted(self, inputs, outputs):
        fs_compute(self, inputs, outputs)
        if self.under_approx:
            counts["fd_runs"] += 1
            counts["model_runs"] += 1

    def flown(*args, **kwargs):
        res = simulate(*args, **kwargs)
        counts["guidance_flights"] += int(getattr(res, "guidance_flights", 0) or 0)
        return res
    ust.UpperStageTrajectory.compute = counted
    fst.FirstStageTrajectoryComp.compute = fs_counted
    ust.simulate_upper_stage = flown
    return counts


def worker(case: str, kind: str) -> dict:
    """One measurement in this process (``kind``: "close" or "sweep")."""
    from tsto_mdo.aero import polar_cache
    counts = _counters()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_close_") as tmp:
        if kind == "close":
            from tsto_mdo.case import load_case
            from tsto_mdo.drivers.close import close
            res = close(load_case(case), None, verbose=False, guidance="optimal")
            out = {"status": res.status, "pmf": res.propellant_mass_fraction,
                   "design": res.optimization.design}
        else:
            from tsto_mdo.drivers.doe import run_doe
            path = Path(tmp) / "sweep.toml"
            path.write_text(SWEEP)
            sweep = run_doe(path, Path(tmp) / "out", progress=False, plots=False)
            rows = sweep.rows()
            out = {"points": len(rows), "closed": sum(r.get("closure.status") == "closed" for r in rows)}
    out.update(counts, wall_s=time.perf_counter() - t0, avl_mach_solves=polar_cache.stats()["solved"])
    return out


def _measure(pythonpath: Path, case: str, kind: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(pythonpath), "TSTO_AERO_CACHE": "off"}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", kind, "--case", case]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(pythonpath), check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode or not lines:
        raise RuntimeError(f"{pythonpath}: the {kind} measurement failed:\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1])


def _row(label: str, m: dict) -> str:
    return (f"{label:<6}{m['wall_s']:>9.1f}{m['model_runs']:>8d}{m['fd_runs']:>8d}"
            f"{m['guidance_flights']:>9d}{m['avl_mach_solves']:>7d}   {m.get('status', '')} "
            f"{m.get('pmf', float('nan')):.6f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, help="checkout of the code to compare against")
    parser.add_argument("--case", default=str(ROOT / "cases" / "baseline.toml"))
    parser.add_argument("--sweep", action="store_true", help="also the 16-point closed sweep")
    parser.add_argument("--worker", choices=("close", "sweep"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.case, args.worker)))
        return
    print(f"load: {os.getloadavg()[0]:.2f} (1-min average) on {os.cpu_count()} cores")
    runs = {"new": _measure(ROOT, args.case, "close")}
    if args.old:
        runs["old"] = _measure(args.old.resolve(), args.case, "close")
    print(f"{'':<6}{'wall s':>9}{'runs':>8}{'FD':>8}{'flights':>9}{'AVL':>7}   status PMF")
    for label, m in runs.items():
        print(_row(label, m))
    if "old" in runs:
        o, n = runs["old"], runs["new"]
        print(f"ratio old/new: wall {o['wall_s'] / n['wall_s']:.2f}x, model runs "
              f"{o['model_runs'] / n['model_runs']:.2f}x, guidance flights "
              f"{o['guidance_flights'] / max(n['guidance_flights'], 1):.2f}x, AVL solves "
              f"{o['avl_mach_solves'] / max(n['avl_mach_solves'], 1):.2f}x; PMF new - old "
              f"{n['pmf'] - o['pmf']:+.2e}")
    print(f"load after: {os.getloadavg()[0]:.2f}")
    if args.sweep:
        for label, path in (("new", ROOT), ("old", args.old)):
            if path is None:
                continue
            m = _measure(Path(path).resolve(), args.case, "sweep")
            print(f"sweep {label}: {m['points']} points ({m['closed']} closed) in {m['wall_s']:.0f} s -> "
                  f"{60.0 * m['points'] / m['wall_s']:.2f} points/min; {m['model_runs']} model runs")


if __name__ == "__main__":
    main()
