"""AVL (through optvl) as the vortex-lattice back end (thesis section 2.4.1).

Model, built in Python from the AeroGeometry (no files):

- Wing: the exposed panels, from the fuselage side y = D/2 to the tip, flat (no camber,
  twist or dihedral), mirrored (AVL ``iysym = 1`` symmetry plane: half the unknowns).
- Fuselage: a flat plate in the wing plane, as wide as the body at each station (the
  body's equivalent radius from its area distribution), from the nose to the base.
  Why a flat plate: in slender-body theory the cross-flow apparent mass of a flat plate
  of width D equals that of a circle of diameter D, so the plate carries the body's
  nose lift and the wing-body carry-over lift; an AVL ``body`` instead adds its
  source/doublet lift on top of wing panels that run through it (lift +33 %, seen with
  optvl 2.5.0). The check (tests): the wing-plate C_L_alpha agrees with the
  Pitts-Nielsen-Kaattari wing-body estimate built from AVL's own exposed wing,
  C_L_alpha,e S_e/S (1 + r/s)^2 + 2 pi r^2 / S (NACA Report 1307, slender-body K_W(B)+K_B(W)).
- Vertical tail: lies in the symmetry plane and carries no load at zero sideslip, so
  it is left out of the lattice (it enters the friction drag); the symmetric model is
  exact for it.
- Further lifting surfaces (``AeroGeometry.tail_surfaces``, :func:`surface_layout`): each
  flat, at its place (root trailing edge ``root_te_to_base`` ahead of the base), mirrored
  by the symmetry plane. Horizontal tails and canards from the body side (or their
  ``lateral_position``) in the wing plane, dihedral ``cant``; a pair of fins (count 2) at
  +-``lateral_position``, root on the body's upper surface, tilted ``cant`` from the
  vertical: their horizontal projection carries lift (canted 90 deg a fin is a horizontal
  surface). A single centreline fin stays out (above). Mesh: :class:`AVLMesh`.
  Why every tail surface has a strip edge on each trailing leg of the wing and the plate
  inside its span (:class:`AVLMesh`): a tail in the wing plane lies in the wing's trailing
  legs (as the wing in a canard's), and a leg passing near a control point induces a
  spurious velocity. With the default strips, the M 0.3 C_L_alpha increment of a 7 m^2 tail
  behind the baseline wing (moved 3.5 m forward) jumped between +0.28 and -0.23 (then a
  negative k) for root shifts of 0.01-0.1 m. Giving each tail its own AVL component (AVL
  applies its finite core, ``VRCOREW`` x strip width, only between components) smooths it
  but does not converge (+0.20 / +0.17 / +0.10 / -0.01 from the default to the 24x48 mesh:
  the core shrinks with the strips). With the legs on tail strip edges, midway between
  tail control points, and one component (no core), it converges: +0.337 / +0.323 / +0.323
  (default, 16x32, 24x48 wing meshes); on the bare wing the coplanar value equals that of
  a tail raised 0.01 m (0.1634 / 0.1465 / 0.1425 against 0.1636 / 0.1462 / 0.1424), as the
  continuity of a vortex sheet's normal velocity requires.
  Canards are the exception, and a limitation: with the wing in a coplanar canard's legs
  the singular kernel diverges even with the edges aligned (increment of a 3 m^2 canard,
  bare wing: -0.18 / -1.07 / -9.0 / -17.5 at the default, 12x24, 16x32, 24x48 meshes), so
  a canard is its own component, regularised by AVL's core, and its increment is only
  bounded, not converged: +0.200 / +0.194 / +0.250 / +0.240 (raised 0.3 m out of the wing
  plane, one component: +0.149 / +0.108 / +0.097 / +0.095).
- Fins standing on the wing plane (a pair with lateral_position >= D/2, root z = 0) sit on
  a trailing leg of the wing's root: a 0-deg pair there added +0.094 (3 %) where the same
  pair on the body top adds +0.002; a caveat of the flat plate model for wing-mounted fins.
- Wing placement: the wing's theoretical root trailing edge sits
  ``AeroGeometry.wing_root_te_to_base`` ahead of the fuselage base (the geometry model's
  placement rule, ``first_stage.fuselage.wing_position_*``; 0 = flush, as the thesis figures).

Mach enters through AVL's Prandtl-Glauert transformation. Per Mach, one solve at
alpha = 0 gives C_L0 and dC_L/dalpha (AVL's own linear stability derivative) and one
at alpha_k gives k from the Trefftz-plane induced drag; the factorised influence matrix
is reused between the two (AVL refactorises only after a Mach change). Results are
cached per (geometry, mesh, Mach), in the process and on disk (:mod:`tsto_mdo.aero.polar_cache`).

Planform derivatives: none from here. The mission differences the aerodynamics and the
first-stage flight as one block (``first_stage_flight.approx_totals``) and the optimizer the
whole model, so an adjoint of the polar alone would not enter any derivative: optvl's
adjoint (an earlier version of this module chained it to the panel parameters) was deleted.

optvl prints from Fortran; every call runs with stdout/stderr sent to /dev/null.
"""
from __future__ import annotations

import contextlib
import importlib.metadata
import os
import sys
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import openmdao.api as om

from ..physics.friction import exposed_wing
from ..physics.shapes import SURFACE_ROLES, LiftingSurface
from . import polar_cache
from .polar import VLMPolar, check_subsonic_mach
from .geometry import AeroGeometry

_FD_LOCK = threading.Lock()


@contextlib.contextmanager
def quiet_fortran():
    """Silence output written by compiled code (file descriptors 1 and 2)."""
    with _FD_LOCK:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1), os.dup(2)
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in (*saved, devnull):
                os.close(fd)


@dataclass(frozen=True)
class AVLMesh:
    """Vortex-lattice resolution (per half model).

    Convergence study, baseline wing + fuselage plate at M 0.5 (wing c x s, body c x s,
    vortices: CL_alpha, k, time per Mach): 4x8/6x4, 56: 3.290, 0.10126, 1.5 ms;
    6x12/8x4, 104: 3.328, 0.10093, 4 ms; 8x16/12x4, 176: 3.339, 0.10087, 9-11 ms;
    12x24/16x6, 400: 3.323, 0.10106, 55 ms; 16x32/24x8, 704: 3.321, 0.10114, 210 ms;
    24x48/32x8, 1408: 3.325, 0.10113, 1000-1400 ms. The default (8x16/12x4) is within
    0.5 % (CL_alpha) and 0.3 % (k) of the finest mesh at 1 % of its cost.

    Tails, canards and fins (no keys of their own, :func:`surface_stations`):
    ``wing_chordwise`` chordwise vortices and the wing's spanwise density, n = max(2,
    round(wing_spanwise x semi-span / exposed wing semi-span)) vortices per half surface
    (semi-span: half a horizontal surface's span, a fin's height), so that refining the
    wing refines them alike; a surface with a horizontal extent has a strip edge on every
    trailing leg of the wing and the plate inside it (why: the module docstring), and each
    interval between those edges is split into round(n x its share of the span) (>= 1).
    """
    wing_chordwise: int = 8
    wing_spanwise: int = 16
    body_chordwise: int = 12
    body_spanwise: int = 4
    body_sections: int = 4  # sections describing the nose outline of the body plate

    def __post_init__(self):
        for name in ("wing_chordwise", "wing_spanwise", "body_chordwise", "body_spanwise",
                     "body_sections"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and 1 <= v <= 200):
                raise ValueError(f"AVL mesh {name} = {v!r}: must be an integer in [1, 200]")


class LatticeGeometryError(ValueError):
    """An airframe the vortex lattice cannot mesh as described (a property of the case's
    geometry, found before any solve: the drivers make it a case-file error for the case's own
    design, :func:`tsto_mdo.drivers.run_case.run_vehicle`)."""


def validate_geometry(geom: AeroGeometry) -> None:
    """Reject geometries AVL would mesh wrongly (AVL itself often fails silently)."""
    arrays = {"root chord": geom.root_chords, "tip chord": geom.tip_chords, "span": geom.spans}
    n = np.atleast_1d(geom.root_chords).size
    for name, arr in {**arrays, "LE sweep": geom.le_sweeps}.items():
        a = np.atleast_1d(np.asarray(arr, float))
        if a.size != n or not np.all(np.isfinite(a)):
            raise LatticeGeometryError(f"wing panel {name}: need {n} finite values, got {a}")
    if np.any(np.atleast_1d(geom.root_chords) <= 0) or np.any(np.atleast_1d(geom.spans) <= 0):
        raise LatticeGeometryError("wing panel root chords and spans must be > 0 "
                         f"(got chords {geom.root_chords}, spans {geom.spans})")
    if np.any(np.atleast_1d(geom.tip_chords) <= 0):
        raise LatticeGeometryError(f"wing panel tip chords must be > 0 for the vortex lattice, got "
                         f"{geom.tip_chords}")
    if np.any(np.abs(np.atleast_1d(geom.le_sweeps)) >= np.radians(85.0)):
        raise LatticeGeometryError(f"wing panel LE sweep must be within +-85 deg, got "
                         f"{np.degrees(geom.le_sweeps)} deg")
    b = geom.body
    if not (b.length > 0 and b.diameter > 0 and np.all(np.isfinite(b.area))
            and np.all(np.diff(b.x) > 0) and b.x.size >= 2):
        raise LatticeGeometryError("fuselage BodyShape needs length > 0, diameter > 0 and increasing "
                         "stations x with finite areas")
    if b.diameter / 2 >= 0.5 * float(np.sum(geom.spans)):
        raise LatticeGeometryError(f"fuselage diameter {b.diameter} m leaves no exposed wing "
                         f"(span {np.sum(geom.spans)} m)")
    for i, surf in enumerate(geom.tail_surfaces):
        _validate_surface(geom, surf, "vertical tail (vt_*)" if i == 0 else f"surfaces[{i - 1}]")


def _validate_surface(geom: AeroGeometry, s: LiftingSurface, label: str) -> None:
    """A tail, canard or fin the lattice can place: the reason, naming the surface, if not."""
    where = f"{label} ({s.role})"
    vals = (s.root_chord, s.tip_chord, s.span, s.le_sweep, s.cant, s.root_te_to_base, s.lateral_position)
    if s.role not in SURFACE_ROLES:
        raise LatticeGeometryError(f"{where}: role must be one of {SURFACE_ROLES}")
    if not np.all(np.isfinite(np.asarray(vals, float))):
        raise LatticeGeometryError(f"{where}: chords, span, sweep, cant and position must be finite, got {vals}")
    if s.span <= 0 or s.root_chord <= 0 or s.tip_chord < 0:
        raise LatticeGeometryError(f"{where}: span {s.span} m and root chord {s.root_chord} m must be > 0, "
                         f"tip chord {s.tip_chord} m >= 0")
    if abs(s.le_sweep) >= np.radians(85.0):
        raise LatticeGeometryError(f"{where}: LE sweep must be within +-85 deg, got {np.degrees(s.le_sweep):.1f} deg")
    if s.lateral_position < 0:
        raise LatticeGeometryError(f"{where}: lateral_position {s.lateral_position} m must be >= 0 "
                         "(the root's distance from the symmetry plane)")
    x_le = geom.body.length - s.root_te_to_base - s.root_chord
    if x_le < 0 or s.root_te_to_base < -s.root_chord:
        raise LatticeGeometryError(f"{where}: root from x = {x_le:.3f} to {x_le + s.root_chord:.3f} m lies "
                         f"ahead of the nose or more than its chord behind the base (body "
                         f"0 .. {geom.body.length} m): root_te_to_base {s.root_te_to_base} m must lie "
                         f"in [-root chord, body length - root chord]")
    if s.role == "vertical_fin":
        if s.count == 1:
            if s.cant != 0.0 or s.lateral_position != 0.0:
                raise LatticeGeometryError(f"{where}: a single fin must stand on the centreline, uncanted "
                                 "(the lattice is symmetric); count = 2 gives a mirrored pair")
            return  # out of the lattice (module docstring): no tip chord needed
        if s.count != 2:
            raise LatticeGeometryError(f"{where}: count {s.count}: the symmetric lattice takes one centreline "
                             "fin or a mirrored pair (count 2)")
        if abs(s.cant) > 0.5 * np.pi:
            raise LatticeGeometryError(f"{where}: cant {np.degrees(s.cant):.1f} deg from the vertical must lie "
                             "within +-90 deg")
        if s.lateral_position + s.span * np.sin(s.cant) < 0:
            raise LatticeGeometryError(f"{where}: the fin's tip crosses the symmetry plane (lateral_position "
                             f"{s.lateral_position} m, cant {np.degrees(s.cant):.1f} deg inward)")
        if s.lateral_position == 0.0 and s.cant == 0.0:
            raise LatticeGeometryError(f"{where}: a pair of uncanted fins on the centreline coincide; give "
                             "lateral_position > 0 or a cant (a V tail)")
    else:
        if s.count != 1:
            raise LatticeGeometryError(f"{where}: count {s.count}: a {s.role} is one mirrored pair, count 1")
        if abs(s.cant) >= 0.5 * np.pi:
            raise LatticeGeometryError(f"{where}: dihedral (cant) {np.degrees(s.cant):.1f} deg must lie "
                             "within +-90 deg")
        if 0 < s.lateral_position < 0.5 * geom.body.diameter:
            raise LatticeGeometryError(f"{where}: root at y = {s.lateral_position} m lies inside the body "
                             f"(radius {0.5 * geom.body.diameter} m), on the fuselage plate: give 0 "
                             "(the body side) or a station outside it")
    if s.tip_chord <= 0:
        raise LatticeGeometryError(f"{where}: tip chord must be > 0 for the vortex lattice, got {s.tip_chord}")


@dataclass(frozen=True)
class SurfaceLayout:
    """One lattice surface of the half model (y >= 0): root and tip leading-edge points
    (x, y, z) [m] and chords; the symmetry plane (or ``yduplicate``) adds the image."""
    name: str
    surface: LiftingSurface
    root_le: np.ndarray
    tip_le: np.ndarray
    root_chord: float
    tip_chord: float

    @property
    def semi_span(self) -> float:
        """Root-to-tip distance across the stream (in the y-z plane) [m]."""
        return float(np.hypot(*(self.tip_le - self.root_le)[1:]))

    @property
    def area(self) -> float:
        """True (not projected) area of the half model's copy [m^2]."""
        return 0.5 * (self.root_chord + self.tip_chord) * self.semi_span

    @property
    def projected_area(self) -> float:
        """Planform (x-y) projection of the copy [m^2]: what carries lift at zero sideslip."""
        d = self.tip_le - self.root_le
        return self.area * abs(d[1]) / self.semi_span


def surface_layout(geom: AeroGeometry) -> list[SurfaceLayout]:
    """Where each tail surface sits in the lattice (half model), the one description both
    back ends build (:mod:`tsto_mdo.aero.vsp_model` too).

    Each surface is described in its own plane (span along the surface, LE sweep in that
    plane) and turned about the x axis: a horizontal tail or canard by its dihedral
    ``cant`` from its root at y = ``lateral_position`` (0: the body side D/2), z = 0; a fin
    of a pair by ``cant`` from the vertical, from its root at y = ``lateral_position`` on
    the body's upper surface, z = sqrt(r^2 - y^2) (z = 0 beyond the body side: a fin on the
    wing). Root leading edge x = body length - ``root_te_to_base`` - root chord. The single
    centreline fin is not in the list (no load at zero sideslip, module docstring).
    """
    r = 0.5 * geom.body.diameter
    out = []
    counts = {}
    for s in geom.tail_surfaces:
        if s.role == "vertical_fin" and s.count == 1:
            continue
        counts[s.role] = counts.get(s.role, 0) + 1
        x = geom.body.length - s.root_te_to_base - s.root_chord
        if s.role == "vertical_fin":
            y0 = s.lateral_position
            z0 = float(np.sqrt(max(r * r - y0 * y0, 0.0)))
            h = s.span
            dy, dz = h * np.sin(s.cant), h * np.cos(s.cant)
        else:
            y0 = s.lateral_position if s.lateral_position > 0 else r
            z0 = 0.0
            h = 0.5 * s.span
            dy, dz = h * np.cos(s.cant), h * np.sin(s.cant)
        root = np.array([x, y0, z0])
        tip = root + np.array([h * np.tan(s.le_sweep), dy, dz])
        out.append(SurfaceLayout(f"{s.role}_{counts[s.role]}", s, root, tip, float(s.root_chord),
                                 float(s.tip_chord)))
    return out


def _body_plate_sections(geom: AeroGeometry, n_sections: int, wing_root_x_le: float):
    """(y, x_le, chord) of the fuselage plate: half-width r(x) = sqrt(A(x)/pi) from the nose."""
    b = geom.body
    r_side = 0.5 * b.diameter
    r = np.sqrt(np.maximum(np.asarray(b.area, float), 0.0) / np.pi)
    # the nose outline x(r) up to the first station reaching the side radius
    i_full = int(np.argmax(r >= r_side * (1 - 1e-9))) if np.any(r >= r_side * (1 - 1e-9)) else r.size - 1
    r_nose = np.maximum.accumulate(r[: i_full + 1])
    y = r_side * np.linspace(0.0, 1.0, n_sections + 1)
    x_le = np.interp(y, r_nose, np.asarray(b.x, float)[: i_full + 1])
    x_le[-1] = min(x_le[-1], wing_root_x_le)
    chord = b.length - x_le
    return y, x_le, chord


def build_input_dict(geom: AeroGeometry, mesh: AVLMesh = AVLMesh(), mach: float = 0.0,
                     fuselage: bool = True,
                     vertical_tail: bool = False) -> tuple[dict, dict]:
    """optvl input dictionary and the strip/vortex counts and area it must produce.

    Default: symmetric half model (``iysym = 1``) of the exposed wing plus the fuselage
    plate and the tails, canards and fin pairs of :func:`surface_layout`. ``fuselage=False``
    gives the bare wing through the centreline (the reference planform) with the same
    further surfaces. ``vertical_tail=True`` builds the full model without the symmetry
    plane (every surface mirrored by ``yduplicate``) with a single centreline fin on the
    fuselage top, its root trailing edge ``vt_root_te_to_base`` ahead of the base; used to
    check that leaving that fin out of the symmetric model changes nothing. Reference
    area, span and chord: ``geom.s_ref``, ``b_ref``, ``c_ref``.
    """
    validate_geometry(geom)
    pf = geom.planform
    x0 = geom.wing_apex_x  # theoretical root LE
    wy, wx, wc, wing_area = _wing_sections(geom, fuselage)
    widths = np.diff(wy)
    # spanwise vortices per panel in proportion to its width (at least 1 each)
    nspans = np.maximum(1, np.round(mesh.wing_spanwise * widths / widths.sum())).astype(np.int32)
    mirror = {} if not vertical_tail else {"yduplicate": 0.0}
    surfaces = {"wing": _avl_surface(wy, wx, wc, mesh.wing_chordwise, nspans, 1.0, **mirror)}
    counts = {"strips": int(nspans.sum()), "vortices": int(nspans.sum()) * mesh.wing_chordwise,
              "area": 0.5 * wing_area}
    # trailing legs of the wing (cosine strips per panel) and of the plate (uniform strips)
    legs = [wy[j] + (wy[j + 1] - wy[j]) * 0.5 * (1 - np.cos(np.pi * np.arange(n + 1) / n))
            for j, n in enumerate(nspans)]
    if fuselage:
        legs += _add_body_plate(geom, mesh, wx[0], surfaces, counts, mirror)
    legs = np.unique(np.concatenate(legs))
    _add_further_surfaces(geom, mesh, float(wy[-1] - wy[0]), legs, surfaces, counts, mirror)
    if vertical_tail:
        counts = {k: 2 * v for k, v in counts.items()}
        if geom.vertical_tail.count == 1:  # the centreline fin (a pair is already in the lattice)
            _add_centreline_fin(geom, mesh, surfaces, counts)
    _check_surfaces(surfaces)
    d = {"title": "tsto_mdo", "mach": float(mach), "iysym": 0 if vertical_tail else 1,
         "izsym": 0, "zsym": 0.0, "Sref": geom.s_ref, "Cref": geom.c_ref, "Bref": geom.b_ref,
         "XYZref": np.array([x0 + pf.x_le_mac + 0.25 * pf.mac, 0.0, 0.0]), "CDp": 0.0,
         "surfaces": surfaces, "bodies": {}}
    return d, {"strips": counts["strips"], "vortices": counts["vortices"], "area": counts["area"]}


def _avl_surface(y, x, c, nchord, nsp, sspace, **extra) -> dict:
    """One optvl surface of sections at (x, y) [m] of chords ``c``, ``nsp`` vortices per interval."""
    n = y.size
    return {"num_sections": n, "num_controls": [0] * n, "num_design_vars": [0] * n,
            "xles": np.asarray(x, float), "yles": np.asarray(y, float), "zles": np.zeros(n),
            "chords": np.asarray(c, float), "aincs": np.zeros(n),
            "nchordwise": int(nchord), "cspace": 1.0,  # cosine chordwise
            # explicit vortices per section interval: with surface-level spacing AVL
            # STOPs the process when an interval gets none; with no spacing at all
            # optvl 2.5.0 silently builds zero strips
            "nspans": np.append(nsp, 0).astype(np.int32),
            "sspaces": np.full(n, float(sspace)), "use surface spacing": False,
            "component": 1, **extra}  # wing and plate: one component, one lifting surface


def _wing_sections(geom: AeroGeometry, fuselage: bool):
    """Wing sections (y, x_le from the nose, chord) [m] and the wing's area [m^2]: the exposed
    wing outside the fuselage side, or the whole planform through the centreline."""
    x0 = geom.wing_apex_x
    if fuselage:
        ex = exposed_wing(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps, 0.5 * geom.body.diameter)
        return ex.y, x0 + ex.x_le, ex.chord, ex.total_area
    pf = geom.planform
    pf_y, pf_x, pf_c = (np.asarray(v) for v in (pf.y_stations, pf.x_le_stations, pf.chord_stations))
    return pf_y, x0 + pf_x, pf_c, pf.area


def _add_body_plate(geom, mesh: AVLMesh, x_wing_root, surfaces, counts, mirror) -> list:
    """The fuselage plate inside the wing root, added to ``surfaces`` and ``counts``; returns
    its trailing legs (uniform strips)."""
    yb, xb, cb = _body_plate_sections(geom, mesh.body_sections, x_wing_root)
    nspans_b = np.maximum(1, np.round(mesh.body_spanwise * np.diff(yb) / yb[-1])).astype(np.int32)
    surfaces["fuselage"] = _avl_surface(yb, xb, cb, mesh.body_chordwise, nspans_b, 0.0, **mirror)
    counts["strips"] += int(nspans_b.sum())
    counts["vortices"] += int(nspans_b.sum()) * mesh.body_chordwise
    counts["area"] += float(np.sum(np.diff(yb) * 0.5 * (cb[:-1] + cb[1:])))
    return [yb[j] + (yb[j + 1] - yb[j]) * np.arange(n + 1) / n for j, n in enumerate(nspans_b)]


def _add_further_surfaces(geom, mesh: AVLMesh, wing_semi_span, legs, surfaces, counts, mirror) -> None:
    """The tails, canards and fin pairs of :func:`surface_layout`, their strips on the wing's legs."""
    for lay in surface_layout(geom):
        t = surface_stations(lay, surface_spanwise(mesh, lay.semi_span, wing_semi_span), legs)
        pts = lay.root_le + t[:, None] * (lay.tip_le - lay.root_le)
        surf = _avl_surface(pts[:, 1], pts[:, 0], lay.root_chord + t * (lay.tip_chord - lay.root_chord),
                            mesh.wing_chordwise, np.ones(t.size - 1), 0.0, **mirror)
        surf["zles"] = pts[:, 2]
        if lay.surface.role == "canard":  # the wing in its legs: AVL's finite core (docstring)
            surf["component"] = 2 + len(surfaces)
        surfaces[lay.name] = surf
        counts["strips"] += t.size - 1
        counts["vortices"] += (t.size - 1) * mesh.wing_chordwise
        counts["area"] += lay.area


def _add_centreline_fin(geom, mesh: AVLMesh, surfaces, counts) -> None:
    """A single fin on the fuselage top (the full model's check), its root TE placed from the base."""
    vt = geom.vertical_tail
    z0 = 0.5 * geom.body.diameter
    xt = geom.body.length - vt.root_te_to_base - vt.root_chord
    n_span = max(2, mesh.wing_spanwise // 3)
    tail = _avl_surface(np.array([0.0, vt.span]), np.array([xt, xt + vt.span * np.tan(vt.le_sweep)]),
                        np.array([vt.root_chord, vt.tip_chord]), mesh.wing_chordwise, np.array([n_span]), 1.0)
    # a vertical surface: sections stacked in z
    tail["zles"], tail["yles"] = tail["yles"] + z0, np.zeros(2)
    surfaces["vtail"] = tail
    counts["strips"] += int(n_span)
    counts["vortices"] += int(n_span) * mesh.wing_chordwise
    counts["area"] += 0.5 * (vt.root_chord + vt.tip_chord) * vt.span


def _check_surfaces(surfaces) -> None:
    """AVL STOPs the whole process on these: refuse them here."""
    for name, surf in surfaces.items():
        # distance along the surface from its first section (y and z: fins stand in z)
        stations = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(surf["yles"]), np.diff(surf["zles"])))])
        if np.any(surf["nspans"][:-1] < 1) or np.any(surf["chords"] <= 0) \
                or np.any(np.diff(stations) <= 0):
            raise ValueError(f"vortex-lattice surface {name!r} needs distinct section stations,"
                             f" chords > 0 and >= 1 spanwise vortex per interval: got y "
                             f"{surf['yles']}, z {surf['zles']}, chords {surf['chords']}, vortices "
                             f"{surf['nspans']}")


def surface_spanwise(mesh: AVLMesh, semi_span: float, wing_semi_span: float) -> int:
    """Spanwise vortices of one tail surface (half model): the wing's density per metre,
    at least 2 (:class:`AVLMesh`)."""
    return int(max(2, round(mesh.wing_spanwise * semi_span / wing_semi_span)))


def surface_stations(lay: SurfaceLayout, n: int, legs) -> np.ndarray:
    """Strip edges of a tail surface as fractions 0 .. 1 of its span (:class:`AVLMesh`).

    With a horizontal extent, an edge on every trailing leg ``legs`` (y of the wing's and
    the plate's strip edges) inside it (however close to the root or tip: a leg left inside
    a strip would pass near its control point); then each interval in round(n x its width)
    equal strips, at least 1. Without (an upright fin): n equal strips."""
    dy = float(lay.tip_le[1] - lay.root_le[1])
    t = np.array([0.0, 1.0])
    if abs(dy) > 1e-9 * lay.semi_span:
        tl = (np.asarray(legs, float) - lay.root_le[1]) / dy
        t = np.unique(np.concatenate([t, tl[(tl > 1e-9) & (tl < 1.0 - 1e-9)]]))
    parts = np.maximum(1, np.round(n * np.diff(t))).astype(int)
    return np.concatenate([np.linspace(a, b, k + 1)[:-1] for a, b, k in zip(t[:-1], t[1:], parts)]
                          + [[1.0]])


class AVLBackend:
    """AVL/optvl vortex-lattice back end (see module docstring)."""
    name = "avl"
    _cache: "OrderedDict[tuple, tuple]" = OrderedDict()  # (geom key, mach) -> polar entries
    _solvers: "OrderedDict[str, object]" = OrderedDict()
    _MAX_SOLVERS = 4
    _MAX_CACHE = 4096

    def __init__(self, mesh: AVLMesh | None = None, alpha_k_deg: float = 4.0,
                 fuselage: bool = True, vertical_tail: bool = False):
        self.mesh = mesh or AVLMesh()
        self.alpha_k_deg = float(alpha_k_deg)
        self.fuselage, self.vertical_tail = bool(fuselage), bool(vertical_tail)

    # ------------------------------------------------------------------ solver set-up
    def _key(self, geom):
        return geom.fingerprint(self.mesh, self.alpha_k_deg, self.fuselage, self.vertical_tail)

    def solver(self, geom: AeroGeometry):
        """A validated OVLSolver for ``geom`` (kept for reuse: at most a few geometries)."""
        key = self._key(geom)
        if key in self._solvers:
            self._solvers.move_to_end(key)
            return self._solvers[key]
        from optvl import OVLSolver

        d, expected = build_input_dict(geom, self.mesh, 0.0, self.fuselage, self.vertical_tail)
        with quiet_fortran():
            s = OVLSolver(input_dict=d)
        counts = s.get_mesh_data()
        area = float(np.sum(s.get_avl_fort_arr("SURF_R", "SSURF")[: len(s.surface_names)]))
        if int(counts["strips"]) != expected["strips"] or int(counts["vortices"]) != expected["vortices"]:
            raise om.AnalysisError(
                f"AVL built {counts['strips']} strips / {counts['vortices']} vortices, expected "
                f"{expected['strips']} / {expected['vortices']}: the lattice is invalid")
        if not np.isclose(area, expected["area"], rtol=1e-6):
            raise om.AnalysisError(f"AVL lattice area {area:.4f} m^2 differs from the "
                                   f"geometry's {expected['area']:.4f} m^2")
        self._solvers[key] = s
        if len(self._solvers) > self._MAX_SOLVERS:
            self._solvers.popitem(last=False)
        return s

    def _solve_mach(self, s, mach: float):
        with quiet_fortran():
            s.set_parameter("Mach", float(mach))
            s.set_variable("alpha", 0.0)
            s.execute_run()
            f0 = s.get_total_forces()
            cla = float(s.get_stab_derivs()["dCL/dalpha"])
            s.set_variable("alpha", self.alpha_k_deg)
            s.execute_run()
            f1 = s.get_total_forces()
        cl0, cl1 = float(f0["CL"]), float(f1["CL"])
        cdi0, cdi1 = float(f0["CDff"]), float(f1["CDff"])
        k = (cdi1 - cdi0) / (cl1**2 - cl0**2)
        vals = np.array([cl0, cla, k])
        if not np.all(np.isfinite(vals)) or cla <= 0 or k <= 0:
            raise om.AnalysisError(f"AVL returned a non-physical polar at Mach {mach}: "
                                   f"CL0 = {cl0}, CL_alpha = {cla}, k = {k}")
        return cl0, cla, k

    def polar(self, geom: AeroGeometry, mach) -> VLMPolar:
        """Potential polar per Mach (see module docstring); cached per geometry and Mach, in
        the process and on disk (:mod:`tsto_mdo.aero.polar_cache`)."""
        m = check_subsonic_mach(mach)
        timings = {}

        def solve(todo):
            s = self.solver(geom)
            rows = np.empty((todo.size, 3))
            for i, mi in enumerate(todo):
                t0 = time.perf_counter()
                rows[i] = self._solve_mach(s, mi)
                timings[float(mi)] = time.perf_counter() - t0
            return rows

        out, counts = polar_cache.cached_rows(self._cache, self._MAX_CACHE, self.cache_id(),
                                              self._key(geom), m, ROW_NAMES, solve)
        return VLMPolar(mach=m, cl0=out[:, 0], cl_alpha=out[:, 1], k_induced=out[:, 2],
                        s_ref=geom.s_ref,
                        info={"backend": "avl", "mesh": self.mesh, "solve_time_s": timings,
                              "polar_cache": counts})

    def cache_id(self) -> tuple:
        """What the disk cache's key holds besides the geometry and options: the back end,
        optvl's version and the source of the modules that build the lattice."""
        return ("avl", solver_version(), polar_cache.code_digest(*MODEL_MODULES))

    @classmethod
    def clear_cache(cls):
        """Empty the in-process polar cache (the disk cache is left as it is)."""
        cls._cache.clear()


# the disk cache's row of one Mach number, and the modules whose source shapes the polar
ROW_NAMES = ("cl0", "cl_alpha", "k_induced")
MODEL_MODULES = (__name__, "tsto_mdo.aero.geometry", "tsto_mdo.physics.friction",
                 "tsto_mdo.physics.planform")


def solver_version() -> str:
    """optvl's package version (the AVL build it wraps)."""
    return "optvl " + importlib.metadata.version("optvl")
