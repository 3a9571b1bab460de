"""Median wall time of one baseline first-stage simulation on prebuilt aero tables.

Run: python benchmarks/bench_first_stage.py [repeats]. Target < 0.3 s.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from tsto_mdo.case import load_case
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.trajectory.first_stage import simulate_first_stage

CASE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


def main(repeats: int = 10) -> dict:
    inp = first_stage_inputs_from_case(load_case(CASE))  # vehicle + aero tables, built once
    times, n_rhs = [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate_first_stage(inp)
        times.append(time.perf_counter() - t0)
        n_rhs = res.n_rhs
    out = {"median_s": statistics.median(times), "min_s": min(times), "n_rhs": n_rhs,
           "repeats": repeats}
    print(f"first-stage baseline simulation: median {out['median_s'] * 1e3:.1f} ms "
          f"(min {out['min_s'] * 1e3:.1f} ms) over {repeats} runs, {n_rhs} rhs evaluations")
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10)
