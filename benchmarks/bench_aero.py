"""Wall time to build the full baseline aero table (target < 2 s cold).

cold      : every cache cleared (table cache and the AVL polar cache) before each build,
            same process (optvl imported and the case loaded once beforehand)
avl-warm  : table cache cleared, AVL polars cached (e.g. only uncertainty factors change)
cached    : table cache hit (unchanged geometry and settings)
first     : the very first build in this process, imports included (one sample)

Run: python benchmarks/bench_aero.py [--repeats N]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, str(ROOT))


def baseline_body(config):
    import openmdao.api as om

    from tsto_mdo import names
    from tsto_mdo.components.case_io import case_input_keys
    from tsto_mdo.components.geometry import GeometryComp
    from tsto_mdo.physics.geometry import body_shape
    prob = om.Problem()
    prob.model.add_subsystem("geo", GeometryComp(**GeometryComp.case_options(config)), promotes=["*"])
    prob.setup()
    for key in case_input_keys(prob.model):  # the case's values, as the vehicle group sets them
        prob.set_val(names.variable(key), names.input_value(config, key), units=names.units(key))
    prob.set_val("first_stage:thrust_vac", 531e3, units="N")  # Table 4.1
    prob.set_val("upper_stage:thrust_vac", 39.8e3, units="N")
    prob.run_model()
    g = lambda k: float(prob.get_val(f"first_stage:fuselage:{k}")[0])  # noqa: E731
    return body_shape(g("length"), g("nose_length"), g("section_area"), g("section_perimeter"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    from tsto_mdo.aero import tables
    from tsto_mdo.aero.avl import AVLBackend
    from tsto_mdo.case import load_case
    config = load_case(ROOT / "cases" / "baseline.toml")
    body = baseline_body(config)
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    table = tables.build_aero_table_from_case(config, body)
    first = time.perf_counter() - t0

    def timed(clear_avl, clear_table):
        out = []
        for _ in range(args.repeats):
            if clear_avl:
                AVLBackend._cache.clear()  # the class-level polar cache
            if clear_table:
                tables.clear_cache()
            t = time.perf_counter()
            tables.build_aero_table_from_case(config, body)
            out.append(time.perf_counter() - t)
        return out

    cold = timed(True, True)
    warm = timed(False, True)
    cached = timed(False, False)
    print(f"baseline aero table {table.mach.size} Mach x {table.alpha_deg.size} alpha "
          f"(M {table.mach[0]:g}..{table.mach[-1]:g}, alpha {table.alpha_deg[0]:g}..{table.alpha_deg[-1]:g} deg)")
    print(f"setup (imports, case, body)  {t_setup:8.3f} s")
    print(f"first build                  {first:8.3f} s")
    for name, ts in (("cold", cold), ("avl-warm", warm), ("cached", cached)):
        print(f"{name:<10} median {statistics.median(ts):9.4f} s  (min {min(ts):.4f}, max {max(ts):.4f}, n={len(ts)})")
    sub = table.extra["timing_s"]
    print("split of the first build: " + ", ".join(f"{k} {v:.4f} s" for k, v in sub.items()))
    print("target cold < 2 s:", "met" if statistics.median(cold) < 2.0 else "MISSED")
    vspaero_table(config, body)
    return np.median(cold)


def vspaero_table(config, body):
    """The same table with the VSPAERO back end, cold (one sweep call), when OpenVSP is installed."""
    from tsto_mdo.aero import tables
    from tsto_mdo.aero.backend import backend_unavailable
    from tsto_mdo.case import with_overrides
    reason = backend_unavailable("vspaero")
    if reason:
        print(f"vspaero: skipped ({reason.splitlines()[0][:80]})")
        return
    t = time.perf_counter()
    tables.build_aero_table_from_case(with_overrides(config, {"aero.backend": "vspaero"}), body, use_cache=False)
    print(f"vspaero cold (one VSPAERO call, {len(config.aero.mach_subsonic)} subsonic Mach) "
          f"{time.perf_counter() - t:8.2f} s  (goal <= 15 s)")


if __name__ == "__main__":
    main()
