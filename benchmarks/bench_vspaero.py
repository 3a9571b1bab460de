"""VSPAERO back end: one sweep call per table vs one call per Mach, and the cross-check
against AVL (baseline and alternative wing, M 0.1-0.9). Needs OpenVSP (skips without).

sweep     : one VSPAERO call over the case's 10 subsonic Mach numbers (the table path)
per-Mach  : ten calls of one Mach each (the old back end's pattern)
check     : C_L_alpha and k of VSPAERO against AVL on the same vehicle (exposed wing +
            body plate, AVL's default) and AVL's bare reference wing

mesh      : (--mesh-study) C_L_alpha and k of the bare baseline wing and the vehicle at
            M 0.3 over 12-96 strips x 8-24 chordwise panels (and 48 x 32), against their
            Richardson-extrapolated values (about 15 min; numbers in aero/vspaero.py)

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


SPANWISE = (12, 24, 48, 64, 96)
CHORDWISE = (8, 12, 16, 24)
CHORD_CHECK = (48, 32)  # the chordwise correction: this mesh against (48, 24)


def mesh_study(geom, mach=0.3, spanwise=SPANWISE, chordwise=CHORDWISE, nose_chordwise=8):
    """C_L_alpha and k of the bare wing and of the vehicle over the spanwise x chordwise
    grid (and CHORD_CHECK), each against the extrapolated value (see extrapolate; the
    numbers are in aero/vspaero.py's docstring)."""
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    res = {}
    meshes = [(ws, wc) for ws in spanwise for wc in chordwise] + [CHORD_CHECK]
    for bare in (True, False):
        what = "bare wing" if bare else "vehicle"
        print(f"{what}: wing span x chord / nose chord   CL_alpha   k(CDiw)  time [s]", flush=True)
        for ws, wc in meshes:
            be = VSPAeroBackend(wing_spanwise=ws, wing_chordwise=wc, nose_chordwise=nose_chordwise,
                                fuselage=not bare)
            t0 = time.perf_counter()
            p = be.polar(geom, [mach])
            dt = time.perf_counter() - t0
            res[(what, ws, wc)] = (float(p.cl_alpha[0]), float(p.k_induced[0]), dt)
            print(f"  {ws:3d} x {wc:2d} / {nose_chordwise:2d}  {p.cl_alpha[0]:8.4f}  "
                  f"{p.k_induced[0]:8.5f}  {dt:6.1f}", flush=True)
    for what in ("bare wing", "vehicle"):
        ext = []
        for j, name in ((0, "CL_alpha"), (1, "k")):
            e = extrapolate({(ws, wc): v[j] for (w, ws, wc), v in res.items() if w == what})
            ext.append(e["value"])
            print(f"{what} {name}: extrapolated {e['value']:.5f} (spanwise order {e['p_span']:.2f}, "
                  f"chordwise correction {e['d_chord']:+.5f})", flush=True)
        for (w, ws, wc), v in sorted(res.items()):
            if w == what:
                ok = all(abs(v[j] / ext[j] - 1) <= 0.01 for j in (0, 1))
                print(f"    {ws:3d} x {wc:2d}: CL_alpha {v[0] / ext[0] - 1:+7.2%}  k {v[1] / ext[1] - 1:+7.2%}"
                      f"{'  within 1 %' if ok else ''}")
    return res


def extrapolate(vals, spans=(24, 48, 96), chord=24, chord_check=CHORD_CHECK):
    """Extrapolated value of vals[(spanwise, chordwise)]: Richardson on the strip counts
    ``spans`` (ratio 2) at ``chord`` panels, plus the chordwise correction
    vals[chord_check] - vals[(chord_check[0], chord)] (the chordwise lines are not monotonic
    up to 24 panels and flat beyond). Errors taken as additive."""
    f1, f2, f3 = (vals[(n, chord)] for n in spans)
    d12, d23 = f1 - f2, f2 - f3
    r = spans[1] / spans[0]
    if d12 * d23 <= 0 or spans[2] / spans[1] != r:
        raise ValueError(f"Richardson needs monotonic values at a constant ratio, got {f1}, {f2}, {f3}")
    p = np.log(d12 / d23) / np.log(r)
    span_limit = f3 - d23 / (r**p - 1.0)
    d_chord = vals[chord_check] - vals[(chord_check[0], chord)]
    return {"value": span_limit + d_chord, "p_span": float(p), "d_chord": float(d_chord)}


if __name__ == "__main__":
    sys.exit(main())
