"""Lift and lift-dependent drag of the whole vehicle, continuous from low subsonic to M 20+.

One set of functions gives C_L(M, alpha) and the lift-dependent drag C_Di(M, alpha) on any
Mach grid (coefficients on ``geom.s_ref``):

* M <= M_a = ``MACH_SUBSONIC_END`` (0.85): the vortex-lattice polar (Prandtl-Glauert),
  C_L = C_L0 + C_L_alpha alpha, and the leading-edge suction analogy (thesis Eq. 2.34-2.45):
  C_Di = K_T k C_L^2 + (1 - K_T) C_L tan(alpha). M_a sits below the drag-divergence Mach of
  the thin swept wings of the designs (Raymer section 12.4: the subsonic lift-curve slope
  holds to about there).
* M >= M_b = ``MACH_SUPERSONIC_START`` (1.2, Raymer's lower end of supersonic theory; at
  M 1.2 sqrt(M^2 - 1) = 0.66 and the flat-plate shock stays attached to 3.9 deg) the
  wing-body-tail model :func:`supersonic_lift`:

  - wing: the 2-D flat-plate normal force of shock-expansion theory blended with modified
    Newtonian theory at hypersonic Mach and large alpha
    (:func:`tsto_mdo.physics.shock_expansion.flat_plate_normal_force`), scaled by the
    equivalent arrow wing's 3-D factor R(M) = C_L_alpha,arrow (Eq. 2.55) / (4 / beta): its
    small-alpha slope is the arrow wing's, R -> 1 as the leading edge turns supersonic at
    high Mach; gross (theoretical) wing area, which contains the body carry-over of
    Pitts-Nielsen-Kaattari's K_B(W) (for r/s <= 0.2 their (1 + r/s)^2 on the exposed
    delta is within 8 % of the gross area);
  - body: slender-body potential lift plus viscous cross-flow (Jorgensen, NASA TR R-474,
    :func:`tsto_mdo.physics.body_lift.body_normal_force`) of the fuselage ahead of the wing
    apex (cross-section A_b there, planform A_p there; aft of it the body is inside the
    gross wing);
  - horizontal tails and canards: the same flat-plate law on their exposed area with their
    own equivalent arrow wing's R (an unswept surface, which has none, takes the rectangular
    wing's 1 - 1/(2 beta A), Bonney), times K_W(B) + K_B(W) = (1 + r/s)^2 (NACA TR 1307);
    a horizontal tail behind the wing sees alpha (1 - d eps/d alpha) with the far-wake
    downwash d eps/d alpha = 2 C_L_alpha,wing / (pi A_wing) (elliptic loading, clipped to
    [0, 0.9]); a canard sees the free stream (its downwash on the wing is neglected);
    a dihedral phi loads a horizontal surface at alpha cos(phi) and cos(phi) of its normal
    force lifts; a fin canted phi from the vertical at alpha sin(phi), sin(phi) lifting:
    an upright fin gives no lift in symmetric flight;
  - C_L = C_N cos(alpha); C_Di = C_N sin(alpha) - K_T T, with T = (Eq. 2.57) the arrow
    wing's full leading-edge thrust where its leading edge is subsonic (m < 1), K_T the
    suction analogy (0 for a supersonic leading edge). Without suction this is the pressure
    drag of the same surface model (shock expansion / Newtonian: C_D = C_N sin(alpha)).
* M_a < M < M_b: :func:`tsto_mdo.physics.transonic.hermite_bridge` of C_L and C_Di at each
  alpha (so of C_L0, C_L_alpha and the drag parameters), matching value and Mach slope of
  both theories: C1 in Mach. The subsonic slope is the backward difference of the lattice
  over ``VLM_SLOPE_STEP``; the supersonic one a central difference.

The lattice therefore runs on the grid's Mach numbers <= M_a and on M_a - 0.01, M_a when the
grid has bridge rows. Horizontal tails and canards are in the supersonic model only (the
lattice models wing, body plate and vertical tail).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.arrow_wing import equivalent_arrow_wing, le_parameter, lift_slope, suction_term
from ..physics.body_lift import body_normal_force, planform_area, surface_body_interference
from ..physics.shock_expansion import flat_plate_normal_force
from ..physics.suction import drag_with_suction
from ..physics.transonic import hermite_bridge
from .backend import get_backend
from .geometry import AeroGeometry
from .polar import VLMPolar
from .reynolds import DEFAULT_REFERENCE_ALTITUDE_M, reference_reynolds_per_m
from .subsonic import suction_fraction_table

MACH_SUBSONIC_END = 0.85  # M_a: vortex lattice up to here
MACH_SUPERSONIC_START = 1.2  # M_b: wing-body-tail supersonic model from here
VLM_SLOPE_STEP = 0.01  # lattice Mach step of the bridge's subsonic end slope
SUPERSONIC_SLOPE_STEP = 1e-3  # central-difference step of the supersonic end slope
DOWNWASH_MAX = 0.9


@dataclass(frozen=True)
class LiftResult:
    mach: np.ndarray  # (nM,)
    alpha_deg: np.ndarray  # (nA,)
    cl: np.ndarray  # (nM, nA)
    cdi: np.ndarray  # (nM, nA) lift-dependent drag (no uncertainty factor)
    cl_alpha: np.ndarray  # (nM,) small-alpha slope [1/rad]
    cl0: np.ndarray  # (nM,)
    k_t: np.ndarray  # (nM, nA) leading-edge suction fraction used
    weight_newton: np.ndarray  # (nM, nA) modified-Newtonian share of the wing's flat plate
    regime: np.ndarray  # (nM,) "subsonic" | "transonic" | "supersonic"
    vlm_mach: np.ndarray  # Mach numbers the lattice ran on
    polar: VLMPolar | None
    notch_ratio: float


def _surface_factor(root, tip, span, le_sweep, mach):
    """3-D factor R(M) = C_L_alpha / (4 / beta) of a trapezoidal surface (``span`` tip to tip)."""
    beta = np.sqrt(mach * mach - 1.0)
    try:
        aw = equivalent_arrow_wing(np.array([root]), np.array([tip]), np.array([span]), np.array([le_sweep]))
    except ValueError:  # unswept (or a notch |xi| >= 1): the rectangular wing's tip loss
        aspect = span * span / (0.5 * (root + tip) * span)
        return np.clip(1.0 - 1.0 / (2.0 * beta * aspect), 0.0, 1.0)
    return lift_slope(mach, aw.le_sweep, aw.notch_ratio) * beta / 4.0


def supersonic_lift(geom: AeroGeometry, mach, alpha, k_t):
    """Wing + body + tails for M > 1 (module docstring): dict of (nM, nA) ``cl``, ``cdi``,
    ``cn``, ``weight_newton`` and (nM,) ``cl_alpha``; ``alpha`` (nA,) [rad], ``k_t`` (nM, nA)."""
    m = np.atleast_1d(np.asarray(mach, float))
    a = np.atleast_1d(np.asarray(alpha, float))
    beta = np.sqrt(m * m - 1.0)
    pf = geom.planform
    s_ref = float(geom.reference_area) if geom.reference_area > 0 else float(pf.area)  # geom.s_ref
    aw = equivalent_arrow_wing(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps)
    cla_wing = lift_slope(m, aw.le_sweep, aw.notch_ratio)  # on the wing area
    r_wing = cla_wing * beta / 4.0
    cn2d, w_n = flat_plate_normal_force(m[:, None], a[None, :])
    s_w = pf.area / s_ref
    cn = r_wing[:, None] * cn2d * s_w
    cl_alpha = cla_wing * s_w
    # suction (Eq. 2.57-2.59): only where the equivalent arrow wing's leading edge is subsonic
    lm = le_parameter(m, aw.le_sweep)
    kt = np.where(lm[:, None] < 1.0, np.broadcast_to(k_t, cn.shape), 0.0)
    thrust = np.where(lm < 1.0, suction_term(m, aw.le_sweep, aw.notch_ratio), 0.0)[:, None] * a * a * s_w
    # body ahead of the wing apex
    body = geom.body
    x_apex = geom.wing_apex_x
    a_b = float(np.interp(x_apex, body.x, body.area))
    cn = cn + body_normal_force(a, a_b, planform_area(body.x, body.area, x_apex), s_ref)[None, :]
    cl_alpha = cl_alpha + 2.0 * a_b / s_ref
    # tails, canards, canted fins
    radius = 0.5 * body.diameter
    downwash = np.clip(2.0 * cla_wing / (np.pi * pf.aspect_ratio), 0.0, DOWNWASH_MAX)
    for srf in geom.tail_surfaces:
        fin = srf.role == "vertical_fin"
        share = np.sin(srf.cant) if fin else np.cos(srf.cant)
        if abs(share) < 1e-12 or srf.planform_area <= 0.0:
            continue
        span2 = 2.0 * srf.span if fin else srf.span  # a fin as half of a mirrored wing
        r_s = _surface_factor(srf.root_chord, srf.tip_chord, span2, srf.le_sweep, m)
        k_wb = surface_body_interference(radius, radius + 0.5 * span2)
        eff = (1.0 - downwash) if srf.role == "horizontal_tail" else np.ones_like(m)
        cn_s, _ = flat_plate_normal_force(m[:, None], eff[:, None] * share * a[None, :])
        scale = (r_s * k_wb * share)[:, None] * srf.planform_area / s_ref
        cn = cn + scale * cn_s
        cl_alpha = cl_alpha + (r_s * k_wb * share * share * eff) * 4.0 / beta * srf.planform_area / s_ref
    cl = cn * np.cos(a)
    cdi = cn * np.sin(a) - kt * thrust
    return {"cl": cl, "cdi": cdi, "cn": cn, "k_t": kt, "cl_alpha": cl_alpha,
            "weight_newton": w_n, "notch_ratio": aw.notch_ratio}


def subsonic_lift(polar: VLMPolar, s_ref: float, alpha, k_t):
    """Lattice polar with suction (Eq. 2.34-2.35) on ``s_ref``: (cl, cdi, cl_alpha, cl0)."""
    c = polar.s_ref / s_ref  # the lattice's reference area -> the coefficients'
    cl0, cla, k = c * polar.cl0, c * polar.cl_alpha, polar.k_induced / c
    a = np.atleast_1d(np.asarray(alpha, float))[None, :]
    cl = cl0[:, None] + cla[:, None] * a
    cdi = drag_with_suction(0.0, cl, a, k[:, None] * cl * cl, k_t)
    return cl, cdi, cla, cl0


def vlm_mach_numbers(mach, mach_a: float = MACH_SUBSONIC_END, mach_b: float = MACH_SUPERSONIC_START):
    """Mach numbers the lattice must run on for ``mach``: those <= M_a, and the bridge's
    end points M_a - 2 VLM_SLOPE_STEP, M_a - VLM_SLOPE_STEP, M_a when some Mach lies in (M_a, M_b)."""
    m = np.atleast_1d(np.asarray(mach, float))
    need = [m[m <= mach_a]]
    if np.any((m > mach_a) & (m < mach_b)):
        need.append(mach_a - VLM_SLOPE_STEP * np.arange(3.0))
    return np.unique(np.concatenate(need))


def lift_coefficients(geom: AeroGeometry, mach, alpha_deg, *, backend="avl", backend_options=None,
                      altitude_m: float = DEFAULT_REFERENCE_ALTITUDE_M, polar: VLMPolar | None = None,
                      mach_a: float = MACH_SUBSONIC_END, mach_b: float = MACH_SUPERSONIC_START) -> LiftResult:
    """C_L and C_Di (module docstring) on the grid ``mach`` (nM,) x ``alpha_deg`` (nA,).

    ``polar``: a lattice polar already run on (at least) :func:`vlm_mach_numbers`; else the
    back end runs. K_T is the suction analogy at the reference Reynolds number of each Mach
    (standard atmosphere at ``altitude_m``, :func:`tsto_mdo.aero.reynolds.reference_reynolds_per_m`).
    """
    m, a_deg = _checked_grid(mach, alpha_deg, mach_a, mach_b)
    a = np.radians(a_deg)
    sub, sup = m <= mach_a, m >= mach_b
    mid = ~sub & ~sup
    vlm_m = vlm_mach_numbers(m, mach_a, mach_b)
    if vlm_m.size and polar is None:
        be = get_backend(backend, **(backend_options or {})) if isinstance(backend, str) else backend
        polar = be.polar(geom, vlm_m)
    theory = _Theories(geom, a, altitude_m, polar)
    out = {k: np.zeros((m.size, a.size)) if k not in ("cl_alpha", "cl0") else np.zeros(m.size) for k in _KEYS}
    # one evaluation per theory: its grid rows, then the bridge's end points
    h = SUPERSONIC_SLOPE_STEP
    ends_a = mach_a - VLM_SLOPE_STEP * np.arange(3.0) if mid.any() else np.zeros(0)  # M_a, M_a-d, M_a-2d
    ends_b = mach_b + h * np.array([-1.0, 0.0, 1.0]) if mid.any() else np.zeros(0)
    lo = _rows_and_ends(theory.subsonic, m, sub, ends_a, out) if sub.any() or mid.any() else None
    hi = _rows_and_ends(theory.supersonic, m, sup, ends_b, out) if sup.any() or mid.any() else None
    if mid.any():
        for k in _KEYS:
            q_a = lo[k][0]
            dq_a = (3.0 * lo[k][0] - 4.0 * lo[k][1] + lo[k][2]) / (2.0 * VLM_SLOPE_STEP)
            q_b, dq_b = hi[k][1], (hi[k][2] - hi[k][0]) / (2.0 * h)
            out[k][mid] = hermite_bridge(m[mid], mach_a, mach_b, q_a, dq_a, q_b, dq_b)
        out["k_t"] = np.clip(out["k_t"], 0.0, 1.0)
        out["weight_newton"] = np.clip(out["weight_newton"], 0.0, 1.0)
    regime = np.where(sub, "subsonic", np.where(sup, "supersonic", "transonic"))
    for name in ("cl", "cdi"):
        if not np.all(np.isfinite(out[name])):
            raise FloatingPointError(f"lift model: non-finite {name}")  # a bug, not an input error
    aw = equivalent_arrow_wing(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps)
    return LiftResult(mach=m, alpha_deg=a_deg, cl=out["cl"], cdi=out["cdi"], cl_alpha=out["cl_alpha"],
                      cl0=out["cl0"], k_t=out["k_t"], weight_newton=out["weight_newton"], regime=regime,
                      vlm_mach=vlm_m, polar=polar, notch_ratio=aw.notch_ratio)


_KEYS = ("cl", "cdi", "cl_alpha", "cl0", "k_t", "weight_newton")  # the rows each theory gives


def _checked_grid(mach, alpha_deg, mach_a, mach_b):
    """The Mach (nM,) and alpha [deg] (nA,) grids, refused with a ValueError outside the domain."""
    m = np.atleast_1d(np.asarray(mach, float))
    a_deg = np.atleast_1d(np.asarray(alpha_deg, float))
    if m.ndim != 1 or np.any(~np.isfinite(m)) or np.any(m < 0.0):
        raise ValueError(f"Mach numbers must be finite and >= 0, got {m}")
    if a_deg.ndim != 1 or np.any(~np.isfinite(a_deg)) or np.any(np.abs(a_deg) >= 90.0):
        raise ValueError(f"angles of attack must be finite and within (-90, 90) deg, got {a_deg}")
    if not (0.0 < mach_a < 1.0 < mach_b):
        raise ValueError(f"transonic bridge ends must satisfy 0 < M_a < 1 < M_b, got {mach_a}, {mach_b}")
    return m, a_deg


def _rows_and_ends(theory, m, rows, ends, out) -> dict:
    """One evaluation of ``theory`` on the grid's ``rows`` (written into ``out``) and the
    bridge's end points ``ends`` (returned, per key)."""
    r = theory(np.concatenate([m[rows], ends]))
    n = int(rows.sum())
    for k in _KEYS:
        out[k][rows] = r[k][:n]
    return {k: r[k][n:] for k in _KEYS}


class _Theories:
    """The subsonic (lattice polar + suction) and supersonic lift of one geometry at the angles
    ``a`` [rad], each a dict of :data:`_KEYS` rows at the Mach numbers asked."""

    def __init__(self, geom: AeroGeometry, a, altitude_m: float, polar):
        self.geom, self.a, self.altitude_m, self.polar = geom, a, altitude_m, polar

    def k_t(self, mm):
        return suction_fraction_table(self.geom, mm, self.a, reference_reynolds_per_m(mm, self.altitude_m))

    def subsonic(self, mm):
        polar = self.polar
        idx = [int(np.flatnonzero(np.isclose(polar.mach, x, rtol=0, atol=1e-12))[0]) for x in mm]
        rows = VLMPolar(mach=polar.mach[idx], cl0=polar.cl0[idx], cl_alpha=polar.cl_alpha[idx],
                        k_induced=polar.k_induced[idx], s_ref=polar.s_ref)
        kt = self.k_t(mm)
        cl, cdi, cla, cl0 = subsonic_lift(rows, self.geom.s_ref, self.a, kt)
        return {"cl": cl, "cdi": cdi, "cl_alpha": cla, "cl0": cl0, "k_t": kt,
                "weight_newton": np.zeros_like(cl)}

    def supersonic(self, mm):
        r = supersonic_lift(self.geom, mm, self.a, self.k_t(mm))
        r["cl0"] = np.zeros(mm.size)
        return r
