"""The OpenVSP model VSPAERO solves: the reference wing, flat, through the centreline.

- Wing: the case's panels from the centreline to the tip (one OpenVSP WING, one XSec
  segment per panel, mirrored about the XZ plane), flat (no camber, twist, dihedral),
  with each panel's thickness ratio on both of its sections (the tip too). VSPAERO
  solves the camber surface; the thickness enters only its viscous C_Do.
- Fuselage: carried by the wing's carry-through part (slender-body theory: the gross
  wing's lift equals the wing-body's, K_W(B) + K_B(W) ~ (1 + r/s)^2 ... ~ S/S_e; AVL's
  exposed wing + body plate is within 1.2 % of its gross wing, tests of avl.py). Not
  the AVL vehicle, because VSPAERO 7.2.2 cannot join an exposed wing to a body
  (measured, baseline, M 0.3, C_L_alpha per rad; AVL wing + plate 3.223, gross wing
  3.187):
    - plate and exposed wing as two coplanar surfaces: VSPAERO merges their coincident
      trailing-edge nodes, traces "periodic" wake sheets and crashes (exit -11) or gives
      2.79; with a spanwise gap of 0.1 / 1 / 5 % of the body half-width: 4.79 / 2.63 /
      2.26 (no converged value);
    - a thick FUSELAGE (panel method, the project's sections, flat base) with the
      exposed thin wing: 1.46 (the wing root is not sealed to the body: no carry-over);
    - one continuous surface plate + exposed wing with a transition strip of 5 / 10 /
      20 % of the half-width: 3.35 / 3.21 / 3.00 (depends on the strip).
  The gross wing has no junction: 3.183 at the default mesh, 0.1 % from AVL's.
- Vertical tail: in the symmetry plane, no load at zero sideslip: left out (as AVL).
- Placement: the theoretical root trailing edge ``wing_te_offset_m`` ahead of the base
  (moment reference only).

:func:`build_model` returns the expected projected area so the caller can check the
lattice VSPAERO builds against the geometry.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .avl import validate_geometry
from .geometry import AeroGeometry


@dataclass(frozen=True)
class VSPMesh:
    """VSPAERO lattice per half wing (panels): ``wing_spanwise`` panels from the
    centreline to the tip, shared among the case's panels in proportion to their width
    (at least 1 each), uniformly spaced; ``wing_chordwise`` uniformly spaced panels along
    the chord (OpenVSP Tess_W = 2 n + 1 points round the section). The defaults come from
    the convergence study recorded in :mod:`tsto_mdo.aero.vspaero`.
    """
    wing_spanwise: int = 24
    wing_chordwise: int = 12

    def __post_init__(self):
        for name in ("wing_spanwise", "wing_chordwise"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and 2 <= v <= 200):
                raise ValueError(f"VSPAERO mesh {name} = {v!r}: must be an integer in [2, 200]")


def _split(total: int, widths) -> np.ndarray:
    """Integer panel counts per segment in proportion to its width, at least 1 each."""
    w = np.asarray(widths, float)
    return np.maximum(1, np.round(total * w / w.sum())).astype(int)


def _add_flat_wing(vsp, name, y, x_le, chord, tc, nspan, nchord):
    """One mirrored WING geom through the sections (y, x_le, chord); returns its id."""
    n_seg = y.size - 1
    wid = vsp.AddGeom("WING", "")
    vsp.SetGeomName(wid, name)
    for _ in range(n_seg - 1):
        vsp.InsertXSec(wid, 1, vsp.XS_FOUR_SERIES)
    vsp.SetParmVal(wid, "X_Rel_Location", "XForm", float(x_le[0]))
    vsp.SetParmVal(wid, "Y_Rel_Location", "XForm", float(y[0]))
    vsp.SetParmVal(wid, "Tess_W", "Shape", float(2 * nchord + 1))
    vsp.SetParmVal(wid, "LECluster", "WingGeom", 1.0)  # uniform chordwise spacing
    vsp.SetParmVal(wid, "TECluster", "WingGeom", 1.0)
    surf = vsp.GetXSecSurf(wid, 0)
    for i in range(n_seg):  # XSec i+1 is the outboard end of segment i
        xs = f"XSec_{i + 1}"
        vsp.SetDriverGroup(wid, i + 1, vsp.SPAN_WSECT_DRIVER, vsp.ROOTC_WSECT_DRIVER,
                           vsp.TIPC_WSECT_DRIVER)
        dy = float(y[i + 1] - y[i])
        vsp.SetParmVal(wid, "Span", xs, dy)
        vsp.SetParmVal(wid, "Root_Chord", xs, float(chord[i]))
        vsp.SetParmVal(wid, "Tip_Chord", xs, float(chord[i + 1]))
        vsp.SetParmVal(wid, "Sweep", xs, float(np.degrees(np.arctan((x_le[i + 1] - x_le[i]) / dy))))
        vsp.SetParmVal(wid, "Sweep_Location", xs, 0.0)
        vsp.SetParmVal(wid, "Dihedral", xs, 0.0)
        vsp.SetParmVal(wid, "SectTess_U", xs, float(nspan[i] + 1))
        vsp.SetParmVal(wid, "InCluster", xs, 1.0)  # uniform spanwise spacing
        vsp.SetParmVal(wid, "OutCluster", xs, 1.0)
    vsp.Update()
    for k in range(n_seg + 1):  # every section's t/c (the tip one too)
        t = float(tc[min(k, n_seg - 1)] if k < n_seg else tc[-1])
        xsec = vsp.GetXSec(surf, k)
        vsp.SetParmVal(vsp.GetXSecParm(xsec, "ThickChord"), t)
    vsp.Update()
    return wid


def build_model(vsp, geom: AeroGeometry, mesh: VSPMesh = VSPMesh(), wing_te_offset_m: float = 0.0) -> dict:
    """Build the VSPAERO vehicle in a cleared OpenVSP model (see the module docstring).

    Returns ``{"wing": geom id, "area": projected lattice area, both halves [m^2],
    "span": [m], "x_root_le": theoretical root leading-edge x [m]}``.
    """
    validate_geometry(geom)
    pf = geom.planform
    x0 = geom.body.length - wing_te_offset_m - pf.root_chord  # theoretical root LE
    y, x, c = (np.asarray(v, float) for v in (pf.y_stations, pf.x_le_stations, pf.chord_stations))
    tc = np.atleast_1d(np.asarray(geom.thickness_to_chord, float))
    vsp.ClearVSPModel()
    wing = _add_flat_wing(vsp, "wing", y, x0 + x, c, tc, _split(mesh.wing_spanwise, np.diff(y)),
                          mesh.wing_chordwise)
    vsp.Update()
    return {"wing": wing, "area": float(pf.area), "span": 2.0 * float(y[-1]), "x_root_le": float(x0)}
