"""VSPAERO back end: one sweep call per table vs one call per Mach, and the cross-check
against AVL (baseline and alternative wing, M 0.1-0.9). Needs OpenVSP (skips without).

sweep     : one VSPAERO call over the case's 10 subsonic Mach numbers (the table path)
per-Mach  : ten calls of one Mach each (the old back end's pattern)
check     : C_L_alpha and k of VSPAERO against AVL on the same vehicle (exposed wing +
            body plate, AVL's default) and AVL's bare reference wing

mesh      : (--mesh-study) C_L_alpha and k of the baseline vehicle at M 0.3 against
            refinement of each mesh count (run once; numbers in aero/vspaero.py)

Run: python benchmarks/bench_vspaero.py [--skip-timing] [--skip-check] [--mesh-study]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, str(ROOT))

CHECK_MACH = (0.1, 0.3, 0.5, 0.7, 0.9)


def geometry(name):
    from tsto_mdo.aero.geometry import aero_geometry_from_case
    from tsto_mdo.case import load_case
    from tsto_mdo.physics.geometry import body_shape
    body = body_shape(15.6, 1.4 * 2.4, np.pi * 1.2**2, np.pi * 2.4)  # Table 4.1 fuselage
    config = load_case(ROOT / "cases" / f"{name}.toml")
    return config, aero_geometry_from_case(config, body)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--skip-timing", action="store_true")
    ap.add_argument("--skip-check", action="store_true")
    ap.add_argument("--mesh-study", action="store_true")
    args = ap.parse_args(argv)
    try:
        from tsto_mdo.aero.vspaero import (
            VSPAeroBackend,
            VSPAeroUnavailable,
            check_install,
        )
        check_install()
    except VSPAeroUnavailable as exc:
        print(f"bench_vspaero: skipped ({str(exc)[:80]}...)")
        return 0
    from tsto_mdo.aero.avl import AVLBackend

    config, base = geometry("baseline")
    if args.mesh_study:
        mesh_study(base)
    mach = np.asarray(config.aero.mach_subsonic, float)
    if not args.skip_timing:
        VSPAeroBackend.clear_cache()
        t0 = time.perf_counter()
        VSPAeroBackend().polar(base, mach)
        sweep = time.perf_counter() - t0
        VSPAeroBackend.clear_cache()
        t0 = time.perf_counter()
        for m in mach:
            VSPAeroBackend().polar(base, [m])
        per = time.perf_counter() - t0
        AVLBackend.clear_cache()
        t0 = time.perf_counter()
        AVLBackend().polar(base, mach)
        avl = time.perf_counter() - t0
        print(f"baseline {mach.size}-Mach polar: VSPAERO one sweep call {sweep:.1f} s, "
              f"{mach.size} per-Mach calls {per:.1f} s; AVL {avl:.2f} s", flush=True)
    if args.skip_check:
        return 0
    print("wing              Mach  CLa_vsp  CLa_avl  dCLa    CLa_avl_bare   k_vsp   k_avl   dk     "
          "k_avl_bare")
    for name in ("baseline", "alternative_wing"):
        _, g = geometry(name)
        v = VSPAeroBackend().polar(g, CHECK_MACH)
        w = AVLBackend().polar(g, CHECK_MACH)  # the same vehicle: exposed wing + body plate
        r = AVLBackend(fuselage=False).polar(g, CHECK_MACH)  # the bare reference wing
        for i, m in enumerate(CHECK_MACH):
            print(f"{name:16s}  {m:4.2f}  {v.cl_alpha[i]:7.4f}  {w.cl_alpha[i]:7.4f}  "
                  f"{v.cl_alpha[i] / w.cl_alpha[i] - 1:+6.2%}  {r.cl_alpha[i]:7.4f}       "
                  f"{v.k_induced[i]:6.4f}  {w.k_induced[i]:6.4f}  "
                  f"{v.k_induced[i] / w.k_induced[i] - 1:+6.1%}  {r.k_induced[i]:6.4f}", flush=True)
    return 0


def mesh_study(geom, mach=0.3):
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    print("mesh (wing span x chord / nose chord)  CL_alpha   k(CDiw)  time [s]")
    for ws, wc, nc in ((12, 12, 8), (24, 12, 8), (48, 12, 8), (24, 6, 8), (24, 24, 8),
                       (24, 12, 4), (24, 12, 16)):
        be = VSPAeroBackend(wing_spanwise=ws, wing_chordwise=wc, nose_chordwise=nc)
        t0 = time.perf_counter()
        p = be.polar(geom, [mach])
        print(f"{ws:3d} x {wc:2d} / {nc:2d}  {p.cl_alpha[0]:8.4f}  {p.k_induced[0]:8.5f}  "
              f"{time.perf_counter() - t0:6.1f}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
