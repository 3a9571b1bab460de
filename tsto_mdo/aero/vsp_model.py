"""The OpenVSP model VSPAERO solves: the AVL back end's vehicle as one seamless lattice.

AVL's model (avl.py): the exposed wing from the body side y = D/2 plus a flat fuselage
plate, as wide as the body at each station, from the nose to the base. Here the same
planform is cut differently, so that VSPAERO sees one continuous lattice:

- Wing: the case's panels from the centreline to the tip (one OpenVSP WING, mirrored
  about the XZ plane), flat, with a section break at the body side y = D/2; inside the
  body it is the plate's part behind the wing leading edge (the carry-through).
- Nose plate: the plate ahead of the wing leading edge, y in [0, D/2]: leading edge on
  the body's nose outline r(x) = sqrt(A(x)/pi) (the project's area distribution: the
  case's nose length, then the full section), trailing edge on the wing's leading edge.
  Its spanwise nodes are the wing's inner nodes (one plate section per wing strip), so
  VSPAERO merges the seam: the plate sheds no wake of its own and the only trailing edge
  is the wing's, tip to tip (one vortex sheet).
- The one difference from AVL's planform: the wing's trailing edge runs straight to the
  centreline, where AVL's plate ends flush with the base (baseline: 0.35 m^2 more, 0.6 %
  of the lattice, behind the base inside the body's side line).
- Vertical tail: in the symmetry plane, no load at zero sideslip: left out (as AVL).
- Tails and fin pairs (``AeroGeometry.tail_surfaces``): each a flat mirrored WING at its
  place of :func:`tsto_mdo.aero.avl.surface_layout` (the placement both back ends share),
  with AVL's strips (:func:`tsto_mdo.aero.avl.surface_stations`: an edge on every strip
  edge of the wing inside its span), ``wing_chordwise`` panels. A surface whose root is on
  the body side in the wing plane behind the wing (a horizontal tail, fins canted 90 deg)
  runs on through the body to the centreline at its root chord, on the wing's inner strips:
  the body beside it, AVL's plate there, which this cut otherwise lacks (without it the
  M 0.3 C_L_alpha increment of a 7 m^2 tail behind the wing, moved 3.5 m forward, was
  +0.144, with it +0.390 (24 x 12 mesh), AVL +0.323; the body from the wing's trailing edge
  to the tail stays out, so VSPAERO's is the larger: tests/test_lattice_surfaces.py). On the
  bare wing, the same lattice in both, +0.146 against AVL's +0.145. Coplanar sections on the
  wing or the nose plate (overlapping sheets) are refused. Canards are refused: beside the
  nose plate, their wake over its edge and the wing, a 3 m^2 canard gave -0.16 where AVL
  gives +0.2.
- Placement: the theoretical root trailing edge ``AeroGeometry.wing_root_te_to_base`` ahead of the base.
  With the wing ahead of the base, the body between the wing's trailing edge and the base
  is not in the lattice (AVL's plate runs on to the base): at 2 m, C_L_alpha 3.224 against
  AVL's 3.311 (-2.7 %). An aft plate behind the wing's trailing edge, sharing its nodes,
  breaks VSPAERO's wake tracing as the T-junctions below do (three sheets, C_L_alpha 2.40).
- Thickness: each wing panel's t/c on both of its sections (the tip one too). VSPAERO
  solves the camber surface; t/c enters only its viscous C_Do.

Why not AVL's cut (measured, baseline, M 0.3, C_L_alpha per rad; AVL 3.223): VSPAERO
7.2.2 merges coincident trailing-edge nodes, so a plate edge along the exposed wing's
root makes a trailing-edge T-junction: wake sheets traced as "periodic", then a crash
(exit -11) or 2.79; spanwise gaps of 0.1 / 1 / 5 % of D/2 give 4.79 / 2.63 / 2.26. A
thick FUSELAGE (panel method) with the exposed thin wing gives 1.46 (the root is not
sealed to the body). The seamless cut gives 3.217.

:func:`build_model` returns the expected projected area so the caller can check the
lattice VSPAERO builds against the geometry.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .avl import surface_layout, validate_geometry
from .geometry import AeroGeometry

NOSE_THICKNESS_TO_CHORD = 0.01  # the plate is a camber surface; t/c only for VSPAERO's CDo


@dataclass(frozen=True)
class VSPMesh:
    """VSPAERO lattice per half vehicle (panels).

    ``wing_spanwise``: panels from the centreline to the tip, uniformly spaced; those
    inside the body (y < D/2, at least 2) are also the nose plate's strips, one plate
    section per strip on the nose outline; the rest are shared among the case's panels in
    proportion to their width (at least 1 each). ``wing_chordwise`` / ``nose_chordwise``:
    uniformly spaced chordwise panels of the wing / the nose plate (OpenVSP Tess_W =
    2 n + 1 points round the section). Defaults: the convergence study in
    :mod:`tsto_mdo.aero.vspaero`.
    """
    wing_spanwise: int = 64
    wing_chordwise: int = 24
    nose_chordwise: int = 8

    def __post_init__(self):
        for name in ("wing_spanwise", "wing_chordwise", "nose_chordwise"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and 2 <= v <= 200):
                raise ValueError(f"VSPAERO mesh {name} = {v!r}: must be an integer in [2, 200]")


def _split(total: int, widths) -> np.ndarray:
    """Integer panel counts per segment in proportion to its width, at least 1 each."""
    w = np.asarray(widths, float)
    return np.maximum(1, np.round(total * w / w.sum())).astype(int)


def _add_flat_wing(vsp, name, y, x_le, chord, tc, nspan, nchord, z=None):
    """One mirrored WING geom through the sections (y, x_le, chord) (and z: a section's
    span is its distance from the previous one in the y-z plane, its dihedral that line's
    angle, its LE sweep in the section's plane); returns its id."""
    n_seg = y.size - 1
    wid = vsp.AddGeom("WING", "")
    vsp.SetGeomName(wid, name)
    for _ in range(n_seg - 1):
        vsp.InsertXSec(wid, 1, vsp.XS_FOUR_SERIES)
    vsp.SetParmVal(wid, "X_Rel_Location", "XForm", float(x_le[0]))
    vsp.SetParmVal(wid, "Y_Rel_Location", "XForm", float(y[0]))
    if z is not None:
        vsp.SetParmVal(wid, "Z_Rel_Location", "XForm", float(z[0]))
        vsp.SetParmVal(wid, "RotateAirfoilMatchDideralFlag", "WingGeom", 1.0)  # sections normal to the span
    vsp.SetParmVal(wid, "Tess_W", "Shape", float(2 * nchord + 1))
    vsp.SetParmVal(wid, "LECluster", "WingGeom", 1.0)  # uniform chordwise spacing
    vsp.SetParmVal(wid, "TECluster", "WingGeom", 1.0)
    surf = vsp.GetXSecSurf(wid, 0)
    for i in range(n_seg):  # XSec i+1 is the outboard end of segment i
        xs = f"XSec_{i + 1}"
        vsp.SetDriverGroup(wid, i + 1, vsp.SPAN_WSECT_DRIVER, vsp.ROOTC_WSECT_DRIVER,
                           vsp.TIPC_WSECT_DRIVER)
        dy = float(y[i + 1] - y[i])
        dz = 0.0 if z is None else float(z[i + 1] - z[i])
        ds = float(np.hypot(dy, dz))
        vsp.SetParmVal(wid, "Span", xs, ds)
        vsp.SetParmVal(wid, "Root_Chord", xs, float(chord[i]))
        vsp.SetParmVal(wid, "Tip_Chord", xs, float(chord[i + 1]))
        vsp.SetParmVal(wid, "Sweep", xs, float(np.degrees(np.arctan((x_le[i + 1] - x_le[i]) / ds))))
        vsp.SetParmVal(wid, "Sweep_Location", xs, 0.0)
        vsp.SetParmVal(wid, "Dihedral", xs, float(np.degrees(np.arctan2(dz, dy))))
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


def nose_outline(geom: AeroGeometry, y):
    """x of the body's nose outline at half-width(s) ``y`` (r(x) = sqrt(A(x)/pi))."""
    b = geom.body
    r = np.sqrt(np.maximum(np.asarray(b.area, float), 0.0) / np.pi)
    r_side = 0.5 * b.diameter
    full = r >= r_side * (1 - 1e-9)
    i_full = int(np.argmax(full)) if np.any(full) else r.size - 1
    return np.interp(y, np.maximum.accumulate(r[: i_full + 1]), np.asarray(b.x, float)[: i_full + 1])


def _occupied(geom: AeroGeometry, wy, wx, wc, fuselage: bool):
    """x ranges of the wing plane's lattice at span stations: (y_max, f(y) -> (x0, x1)):
    the wing, and inside the body the nose plate ahead of it."""
    x0, r = geom.wing_apex_x, 0.5 * geom.body.diameter

    def span(yq):
        le, te = x0 + np.interp(yq, wy, wx), x0 + np.interp(yq, wy, wx) + np.interp(yq, wy, wc)
        if fuselage:
            le = np.where(yq < r, np.minimum(le, nose_outline(geom, np.minimum(yq, r))), le)
        return le, te
    return float(wy[-1]), span


def _surface_sections(geom: AeroGeometry, lay, mesh: VSPMesh, legs, wing_tip: float, occupied,
                      fuselage: bool):
    """Sections (y, z, x_le, chord) of one tail surface of :func:`surface_layout` (half
    model) and whether it has a carry-through: the strips of
    :func:`tsto_mdo.aero.avl.surface_stations` (an edge on every trailing leg of the wing
    inside its span, as AVL's), one strip each; a surface whose root is on the body side in
    the wing plane behind the wing's trailing edge continues to the centreline at its root
    chord on the wing's inner strips (the plate beside it, which the VSPAERO cut has not:
    the module docstring)."""
    from .avl import surface_spanwise, surface_stations

    if lay.surface.role == "canard":
        raise ValueError(f"{lay.name}: the VSPAERO model does not take canards (its wake runs over "
                         "the nose plate's edge and the wing: C_L_alpha increment of a 3 m^2 canard "
                         "-0.16 where AVL gives +0.2, module docstring): use the AVL back end "
                         "(aero.backend = \"avl\") for this geometry")
    r = 0.5 * geom.body.diameter
    tol = 1e-9 * max(1.0, geom.body.length)
    t = surface_stations(lay, surface_spanwise(mesh, lay.semi_span, wing_tip), legs)
    pts = lay.root_le + t[:, None] * (lay.tip_le - lay.root_le)
    chord = lay.root_chord + t * (lay.tip_chord - lay.root_chord)
    y, z, x = pts[:, 1], pts[:, 2], pts[:, 0]
    y_max, span = occupied
    through = False
    if fuselage and abs(lay.root_le[1] - r) < tol and abs(lay.root_le[2]) < tol:
        yi = np.asarray(legs, float)
        yi = yi[yi < r - tol]
        if float(lay.root_le[0]) >= float(np.max(span(np.append(yi, r))[1])) - tol:
            through = True
            y, z = np.concatenate([yi, y]), np.concatenate([np.zeros(yi.size), z])
            x = np.concatenate([np.full(yi.size, lay.root_le[0]), x])
            chord = np.concatenate([np.full(yi.size, lay.root_chord), chord])
    # coplanar sections must not lie on the wing or the nose plate (overlapping sheets)
    flat = (np.abs(z) < tol) & (y <= y_max + tol)
    if np.any(flat):
        le, te = span(y[flat])
        hit = (x[flat] < te - tol) & (x[flat] + chord[flat] > le + tol)
        if np.any(hit):
            raise ValueError(f"{lay.name}: in the wing plane at y = {y[flat][hit][0]:.3f} m it "
                             f"overlaps the wing or the nose plate (x {x[flat][hit][0]:.3f} .. "
                             f"{x[flat][hit][0] + chord[flat][hit][0]:.3f} m against "
                             f"{le[hit][0]:.3f} .. {te[hit][0]:.3f} m): move it (root_te_to_base) "
                             "or out of the wing plane")
    return y, z, x, chord, through


def _add_tail_surfaces(vsp, geom: AeroGeometry, mesh: VSPMesh, legs, wing_tip: float, occupied,
                       fuselage: bool) -> list[dict]:
    """Every surface of :func:`surface_layout` as a flat mirrored WING geom."""
    out = []
    for lay in surface_layout(geom):
        y, z, x, c, through = _surface_sections(geom, lay, mesh, legs, wing_tip, occupied, fuselage)
        gid = _add_flat_wing(vsp, lay.name, y, x, c, np.full(y.size - 1, lay.surface.thickness_to_chord),
                             np.ones(y.size - 1, int), mesh.wing_chordwise, z=z)
        out.append({"name": lay.name, "id": gid, "strips": y.size - 1, "carry_through": through,
                    # projected (x-y) area of both halves
                    "area": float(np.sum(np.abs(np.diff(y)) * (c[:-1] + c[1:])))})
    return out


def build_model(vsp, geom: AeroGeometry, mesh: VSPMesh = VSPMesh(), fuselage: bool = True) -> dict:
    """Build the VSPAERO vehicle in a cleared OpenVSP model (see the module docstring).

    ``fuselage=False``: the bare reference wing (the same wing lattice, strips and section
    break included, without the nose plate), as AVL's ``fuselage=False``.
    The tails and fin pairs of :func:`surface_layout` in both (the module docstring).
    Returns ``{"wing", "nose": geom ids (nose None for the bare wing), "area": projected
    lattice area, both halves [m^2], "wing_area", "nose_area", "span" [m], "x_root_le":
    theoretical root LE x [m], "strips": wing strips per half, "panels": lattice panels,
    both halves, "surfaces": per tail surface {"name", "id", "strips" (per half),
    "carry_through", "area" (projected, both halves)}}``.
    """
    validate_geometry(geom)
    pf = geom.planform
    x0 = geom.wing_apex_x  # theoretical root LE
    y = np.asarray(pf.y_stations, float)
    r_side = 0.5 * geom.body.diameter
    k, wy, wx, wc, wtc = _wing_stations_with_side_break(geom, r_side)
    inner, outer = _wing_strips(mesh, wy, k, r_side, float(y[-1]))
    nsp = np.concatenate([inner, outer])
    vsp.ClearVSPModel()
    wing = _add_flat_wing(vsp, "wing", wy, x0 + wx, wc, wtc, nsp, mesh.wing_chordwise)
    # the wing's strip edges (its trailing legs), where the tail surfaces get theirs
    legs = np.unique(np.concatenate([np.linspace(wy[i], wy[i + 1], n + 1) for i, n in enumerate(nsp)]))
    occupied = _occupied(geom, wy, wx, wc, fuselage)
    out = {"wing": wing, "nose": None, "wing_area": float(pf.area), "nose_area": 0.0,
           "span": 2.0 * float(y[-1]), "x_root_le": float(x0), "strips": mesh.wing_spanwise,
           "panels": 2 * int(mesh.wing_spanwise) * mesh.wing_chordwise}
    if fuselage:
        _add_nose_plate(vsp, geom, mesh, wy, wx, inner, k, r_side, out)
    out["surfaces"] = _add_tail_surfaces(vsp, geom, mesh, legs, float(y[-1]), occupied, fuselage)
    vsp.Update()
    out["area"] = out["wing_area"] + out["nose_area"] + sum(t["area"] for t in out["surfaces"])
    out["panels"] += 2 * sum(t["strips"] for t in out["surfaces"]) * mesh.wing_chordwise
    return out


def _wing_stations_with_side_break(geom: AeroGeometry, r_side: float):
    """The planform's stations (y, x_le, chord [m], t/c per panel) with a section break at the
    body side (unless a panel boundary is already there), and the break's index ``k``."""
    pf = geom.planform
    y, x, c = (np.asarray(v, float) for v in (pf.y_stations, pf.x_le_stations, pf.chord_stations))
    tc = np.atleast_1d(np.asarray(geom.thickness_to_chord, float))
    near = np.isclose(y, r_side, rtol=0, atol=1e-6 * y[-1])
    if np.any(near):
        k = int(np.argmax(near))
        wy, wx, wc, wtc = y.copy(), x.copy(), c.copy(), tc.copy()
        wy[k] = r_side
        return k, wy, wx, wc, wtc
    k = int(np.searchsorted(y, r_side))
    wtc = np.insert(tc, k - 1, tc[k - 1])  # the split panel keeps its t/c on both parts
    return (k, np.insert(y, k, r_side), np.insert(x, k, np.interp(r_side, y, x)),
            np.insert(c, k, np.interp(r_side, y, c)), wtc)


def _wing_strips(mesh: VSPMesh, wy, k: int, r_side: float, semi_span: float):
    """Spanwise strips per wing segment inside the body (``n_in`` in all, in proportion to
    their widths) and outside it, refused with a ValueError when the mesh is too coarse."""
    n_in = max(2, round(float(mesh.wing_spanwise * r_side / semi_span)))
    if n_in >= mesh.wing_spanwise:
        raise ValueError(f"VSPAERO mesh wing_spanwise = {mesh.wing_spanwise} leaves no strip "
                         f"outside the body (needs > {n_in})")
    inner = _split(n_in, np.diff(wy[: k + 1]))
    inner[-1] += n_in - inner.sum()
    if np.any(inner < 1):
        raise ValueError(f"VSPAERO mesh wing_spanwise = {mesh.wing_spanwise}: too few strips "
                         f"for the {k} panel(s) inside the body")
    return inner, _split(mesh.wing_spanwise - n_in, np.diff(wy[k:]))


def _add_nose_plate(vsp, geom: AeroGeometry, mesh: VSPMesh, wy, wx, inner, k: int, r_side: float, out) -> None:
    """The nose plate ahead of the wing inside the body, one section per wing strip there (so the
    seam nodes coincide); its id, area and panels into ``out``."""
    x0 = geom.wing_apex_x
    yb = np.concatenate([np.linspace(wy[i], wy[i + 1], inner[i] + 1)[:-1] for i in range(k)] + [[r_side]])
    xb = nose_outline(geom, yb)
    te = x0 + np.interp(yb, wy, wx)  # the wing's leading edge
    cb = te - xb
    if np.any(cb <= 0):
        raise ValueError("the wing leading edge lies ahead of the body's nose outline inside the "
                         "body: no nose plate (wing too far forward for the VSPAERO model)")
    out["nose"] = _add_flat_wing(vsp, "nose_plate", yb, xb, cb, np.full(yb.size - 1, NOSE_THICKNESS_TO_CHORD),
                                 np.ones(yb.size - 1, int), mesh.nose_chordwise)
    out["nose_area"] = float(np.sum(np.diff(yb) * (cb[:-1] + cb[1:])))
    out["panels"] += 2 * (yb.size - 1) * mesh.nose_chordwise


def build_friction_model(vsp, geom: AeroGeometry) -> dict:
    """The whole vehicle's wetted surfaces for VSPAERO's viscous zero-lift drag (``CDo``):
    the project's fuselage as a thick OpenVSP FUSELAGE (point nose, the area distribution's
    circular sections to the nose length, the full section to a flat base), the exposed
    wing from the body side (thin, each panel's t/c) and every tail surface (thin, its t/c):
    a single fin on the body top in the symmetry plane (the vertical tail, further
    centreline fins), the others exposed at their places of :func:`surface_layout`,
    mirrored. Only for ``CDo`` at alpha = 0: its lift is not used (the thin exposed wing is
    not sealed to the thick body, see the module docstring).
    """
    from ..physics.friction import exposed_wing

    validate_geometry(geom)
    b = geom.body
    x0 = geom.wing_apex_x
    vsp.ClearVSPModel()
    body = _add_body(vsp, geom)
    ex = exposed_wing(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps, 0.5 * b.diameter)
    tc = np.atleast_1d(np.asarray(geom.thickness_to_chord, float))[ex.panel_index]
    wing = _add_flat_wing(vsp, "exposed_wing", ex.y, x0 + ex.x_le, ex.chord, tc,
                          np.full(ex.y.size - 1, 6), 8)
    tails = []
    for i, s in enumerate(geom.tail_surfaces):
        if not (s.role == "vertical_fin" and s.count == 1):
            continue
        xt = b.length - s.root_te_to_base - s.root_chord
        tail = _add_flat_wing(vsp, "vertical_tail" if i == 0 else f"fin_{i}", np.array([0.0, s.span]),
                              np.array([xt, xt + s.span * np.tan(s.le_sweep)]),
                              np.array([s.root_chord, s.tip_chord]),
                              np.array([s.thickness_to_chord]), np.array([4]), 6)
        vsp.SetParmVal(tail, "Y_Rel_Location", "XForm", 0.0)
        vsp.SetParmVal(tail, "Z_Rel_Location", "XForm", 0.5 * b.diameter)
        vsp.SetParmVal(tail, "X_Rel_Rotation", "XForm", 90.0)  # span along +z
        vsp.SetParmVal(tail, "Sym_Planar_Flag", "Sym", 0.0)  # one fin, in the symmetry plane
        tails.append(tail)
    for lay in surface_layout(geom):
        tails.append(_add_flat_wing(
            vsp, lay.name, np.array([lay.root_le[1], lay.tip_le[1]]),
            np.array([lay.root_le[0], lay.tip_le[0]]), np.array([lay.root_chord, lay.tip_chord]),
            np.array([lay.surface.thickness_to_chord]), np.array([4]), 6,
            z=np.array([lay.root_le[2], lay.tip_le[2]])))
    thick, thin = vsp.SET_FIRST_USER, vsp.SET_FIRST_USER + 1
    vsp.SetSetFlag(body, thick, True)
    for g in (wing, *tails):
        vsp.SetSetFlag(g, thin, True)
    vsp.Update()
    return {"body": body, "wing": wing, "tail": tails[0] if tails else None, "tails": tails,
            "thick_set": thick, "thin_set": thin, "x_root_le": float(x0), "area": None}


def _add_body(vsp, geom: AeroGeometry, n_nose: int = 8, tess_u: int = 33, tess_w: int = 17) -> str:
    """The fuselage as an OpenVSP FUSELAGE with circular sections of the project's area
    distribution and a flat base cap of the full diameter at x = L."""
    b = geom.body
    d = 2.0 * np.sqrt(np.maximum(np.asarray(b.area, float), 0.0) / np.pi)
    xs = np.concatenate([np.linspace(0.0, b.nose_length, n_nose + 1), [b.length]])
    ds = np.interp(xs, np.asarray(b.x, float), d)
    ds[-1] = b.diameter  # flat base: the full section to the end
    fid = vsp.AddGeom("FUSELAGE", "")
    vsp.SetGeomName(fid, "fuselage")
    vsp.SetParmVal(fid, "Length", "Design", float(b.length))
    surf = vsp.GetXSecSurf(fid, 0)
    while vsp.GetNumXSec(surf) < xs.size:
        vsp.InsertXSec(fid, vsp.GetNumXSec(surf) - 2, vsp.XS_CIRCLE)
    vsp.Update()
    for k in range(xs.size):
        vsp.ChangeXSecShape(surf, k, vsp.XS_POINT if k == 0 else vsp.XS_CIRCLE)
    vsp.Update()
    for k in range(xs.size):  # front to back; OpenVSP bounds each station by its neighbours
        xsec = vsp.GetXSec(surf, k)
        vsp.SetParmVal(vsp.GetXSecParm(xsec, "XLocPercent"), float(xs[k] / b.length))
        if k:
            vsp.SetParmVal(vsp.GetXSecParm(xsec, "Circle_Diameter"), float(ds[k]))
        vsp.Update()
    # OpenVSP's default end tangents (+-45 deg) bulge the skin between the last two
    # stations to 2.8 D: a straight cylinder from the nose's end to the base instead
    for k in (xs.size - 2, xs.size - 1):
        vsp.SetXSecTanAngles(vsp.GetXSec(surf, k), vsp.XSEC_BOTH_SIDES, 0.0, 0.0, 0.0, 0.0)
    vsp.SetParmVal(fid, "CapUMaxOption", "EndCap", float(vsp.FLAT_END_CAP))
    vsp.SetParmVal(fid, "Tess_U", "Shape", float(tess_u))
    vsp.SetParmVal(fid, "Tess_W", "Shape", float(tess_w))
    vsp.Update()
    return fid
