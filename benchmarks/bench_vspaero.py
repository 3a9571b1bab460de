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


SPANWISE = (12, 24, 48)
CHORDWISE = (8, 12, 16, 24)


def mesh_study(geom, mach=0.3, spanwise=SPANWISE, chordwise=CHORDWISE, nose_chordwise=8):
    """C_L_alpha and k of the bare wing and of the vehicle over the spanwise x chordwise
    grid, then Richardson extrapolation (numbers in aero/vspaero.py's docstring)."""
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    res = {}
    for bare in (True, False):
        what = "bare wing" if bare else "vehicle"
        print(f"{what}: wing span x chord / nose chord   CL_alpha   k(CDiw)  time [s]", flush=True)
        for ws in spanwise:
            for wc in chordwise:
                be = VSPAeroBackend(wing_spanwise=ws, wing_chordwise=wc, nose_chordwise=nose_chordwise,
                                    fuselage=not bare)
                t0 = time.perf_counter()
                p = be.polar(geom, [mach])
                dt = time.perf_counter() - t0
                res[(what, ws, wc)] = (float(p.cl_alpha[0]), float(p.k_induced[0]), dt)
                print(f"  {ws:3d} x {wc:2d} / {nose_chordwise:2d}  {p.cl_alpha[0]:8.4f}  "
                      f"{p.k_induced[0]:8.5f}  {dt:6.1f}", flush=True)
    for what in ("bare wing", "vehicle"):
        for j, name in ((0, "CL_alpha"), (1, "k")):
            ext = extrapolate({(ws, wc): v[j] for (w, ws, wc), v in res.items() if w == what},
                              spanwise, chordwise)
            print(f"{what} {name}: extrapolated {ext['value']:.5f} (spanwise order "
                  f"{ext['p_span']:.2f}, chordwise order {ext['p_chord']:.2f})", flush=True)
            for (w, ws, wc), v in sorted(res.items()):
                if w == what:
                    print(f"    {ws:3d} x {wc:2d}: {v[j] / ext['value'] - 1:+7.2%}")
    return res


def _richardson(h, f):
    """f(h) = f0 + C h^p through three (h, f) points, h decreasing (any ratios): (f0, p);
    p from the bisection of the ratio equation, None when the differences change sign."""
    (h1, h2, h3), (f1, f2, f3) = h, f
    d12, d23 = f1 - f2, f2 - f3
    if d12 * d23 <= 0:
        return None
    target = d12 / d23

    def g(p):
        return (h1**p - h2**p) / (h2**p - h3**p) - target

    lo, hi = 0.05, 8.0
    if g(lo) * g(hi) > 0:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(lo) * g(mid) > 0 else (lo, mid)
    p = 0.5 * (lo + hi)
    c = d23 / (h2**p - h3**p)
    return f3 - c * h3**p, p


def extrapolate(vals, spanwise, chordwise):
    """Richardson extrapolation of vals[(spanwise, chordwise)] on the two finest lines:
    errors taken as additive, A/n_s^p + B/n_c^q; the chordwise order from the three finest
    chordwise counts at the finest spanwise count, the spanwise one from the three spanwise
    counts at the finest chordwise count."""
    s3, c3 = spanwise[-3:], chordwise[-3:]
    fs, fc = spanwise[-1], chordwise[-1]
    rs = _richardson([1.0 / n for n in s3], [vals[(n, fc)] for n in s3])
    rc = _richardson([1.0 / n for n in c3], [vals[(fs, n)] for n in c3])
    finest = vals[(fs, fc)]
    ds = 0.0 if rs is None else rs[0] - finest  # the spanwise limit's correction
    dc = 0.0 if rc is None else rc[0] - finest
    return {"value": finest + ds + dc, "p_span": float("nan") if rs is None else rs[1],
            "p_chord": float("nan") if rc is None else rc[1], "d_span": ds, "d_chord": dc}


if __name__ == "__main__":
    sys.exit(main())
