"""Throughput of a planform DOE (aspect-ratio factors x LE sweeps, 4 x 4 = 16 cases by
default, `--levels 8` for 64): serial vs `--procs 2` (MPI), in cases per second, and the
speed-up (the 2-rank efficiency). `--closed`: the same sweep with every point closed
(``each_case = "close_guided"``, the self-steering upper stage), in closed points per minute. Each case builds its own aero table (the planform changes), so this is the cost
of a real planform sweep (the disk polar cache is off for both runs, so neither reuses the
other's lattices). MPI start-up (mpirun, imports and set-up on every rank, ~2-3 s)
is included, so small sweeps do not gain.

    python benchmarks/bench_doe.py [--procs N] [--levels L] [--closed]
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from tsto_mdo.drivers.doe import run_doe

ROOT = Path(__file__).resolve().parents[1]
SWEEP = f"""extends = "{(ROOT / 'cases' / 'baseline.toml').as_posix()}"
[case]
name = "bench_doe_planform"
[doe]
generator = "full_factorial"
{{each_case}}
[[doe.factors]]
name = "wing.aspect_ratio_factor"
levels = {{levels}}
lower = 0.85
upper = 1.15
[[doe.factors]]
name = "first_stage.wing.panels[0].le_sweep_deg"
levels = {{levels}}
lower = 40
upper = 52
"""


def serial_against_parallel(case: Path, tmp: Path, procs: int, describe) -> dict:
    """Run the sweep ``case`` serial and on ``procs`` MPI processes; ``describe(result, wall)``
    gives (rate, the line to print). Prints the speed-up; returns procs -> rate."""
    from tsto_mdo.aero import polar_cache
    rates = {}
    for n in (1, procs):
        t0 = time.perf_counter()
        # the disk polar cache off (here and on the ranks): with it, the first run's lattices
        # were the second's, and 2 ranks measured up to 3x the serial rate
        with polar_cache.switched_off():
            res = run_doe(case, tmp / f"p{n}", procs=n, fresh=True, progress=False, plots=False)
        rates[n], line = describe(res, time.perf_counter() - t0)
        print(f"procs={n}: {line}")
    print(f"speed-up with {procs} processes: {rates[procs] / rates[1]:.2f}x")
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--procs", type=int, default=2)
    parser.add_argument("--levels", type=int, default=4, help="levels per factor (cases = levels^2)")
    parser.add_argument("--closed", action="store_true", help="close every point (close_guided)")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_doe_"))
    try:
        case = tmp / "sweep.toml"
        case.write_text(SWEEP.format(levels=args.levels,
                                     each_case='each_case = "close_guided"' if args.closed else ""))
        per, unit = (60.0, "closed points/min") if args.closed else (1.0, "cases/s")

        def describe(res, wall):
            n = len(res.records)
            return per * n / wall, (f"{n} cases ({res.n_ok} ok, {res.n_failed} failed) in {wall:.2f} s "
                                    f"-> {per * n / wall:.2f} {unit}")
        serial_against_parallel(case, tmp, args.procs, describe)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
