"""Subsonic aerodynamics, M < 1 (thesis section 2.4.1, Eq. 2.33-2.45, Fig. 2.9).

Lift and potential induced drag come from a vortex-lattice back end
(:mod:`tsto_mdo.aero.backend`), zero-lift drag from the skin-friction component
build-up (:mod:`tsto_mdo.physics.friction`, the role of VSPAERO's parasite drag in the
thesis) plus the base drag of the blunt engine base (:mod:`tsto_mdo.physics.base_drag`,
Hoerner; switch ``include_base_drag``), vortex drag from the leading-edge suction
analogy (:mod:`tsto_mdo.physics.suction`):

    C_L = C_L0 + C_L_alpha alpha
    C_D0 = C_D,f + C_D,base
    C_D = f0 C_D0 + fi [K_T k C_L^2 + (1 - K_T) C_L tan(alpha)]      (Eq. 2.34-2.35)

Why the base drag: the fuselage ends in a flat 2.4 m engine base (4.5 m^2, 11 % of the
wing area). Its subsonic drag (Hoerner: C_D,base ~ 0.11 on the base area for this
forebody) is ~0.013 on S_ref, as large as the whole friction build-up; the flying
vehicle has it (the thesis leaves it out only where it compares with sting-mounted
wind-tunnel models). Without it the baseline max L/D at M 0.3 is 13.3, with it 8.85
(15.6 m fuselage), against the thesis glide ratio 7.8 (section 5.1).

with the uncertainty factors f0 = ``cd0_factor`` and fi = ``cdi_factor`` (thesis
section 4.4.2) applied to the zero-lift and the whole lift-dependent part.

Reynolds number (friction and Eq. 2.42): the tables are functions of Mach and alpha
only, so the flight Reynolds number is taken at a reference condition per Mach: the
standard atmosphere at ``altitude_m`` (default 10 km, the middle of the subsonic glide
back from ~22 km after re-entry) flown at that Mach, Re/l = rho a M / mu, with the speed
floored at M = 0.1 (no Reynolds number exists at rest; take-off runs above it). Pass
``reynolds_per_m`` (scalar or one value per Mach) to override.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics import friction as fr
from ..physics.base_drag import subsonic_base_drag
from ..physics.planform import panel_stations, sweep_at_fraction, vertical_tail_properties
from ..physics.suction import drag_with_suction, wing_suction_fraction
from .backend import get_backend
from .polar import VortexLatticeBackend, check_subsonic_mach
from .reynolds import DEFAULT_REFERENCE_ALTITUDE_M, REYNOLDS_MIN_MACH, reference_reynolds_per_m  # noqa: F401
from .geometry import AeroGeometry
from .table import max_lift_to_drag

SUCTION_SECTIONS_PER_PANEL = 12  # spanwise sections for K_T (midpoint rule)


@dataclass(frozen=True)
class SubsonicResult:
    mach: np.ndarray  # (nM,)
    alpha_deg: np.ndarray  # (nA,)
    cl: np.ndarray  # (nM, nA)
    cd: np.ndarray  # (nM, nA)
    cd0: np.ndarray  # (nM,) zero-lift drag after cd0_factor
    cd_friction: np.ndarray  # (nM,) friction build-up (before cd0_factor)
    cl_alpha: np.ndarray  # (nM,) [1/rad]
    cl0: np.ndarray  # (nM,)
    k_induced: np.ndarray  # (nM,) C_Di,P = k C_L^2
    K_T: np.ndarray  # (nM, nA) attained leading-edge suction fraction
    reynolds_per_m: np.ndarray  # (nM,) [1/m]
    s_ref: float  # [m^2]
    cd_friction_parts: dict = field(default_factory=dict)  # component -> (nM,)
    info: dict = field(default_factory=dict)
    cd_base: np.ndarray | None = None  # (nM,) base drag (before cd0_factor); zeros if omitted

    def lift_to_drag(self):
        return self.cl / self.cd

    def max_lift_to_drag(self):
        """Per Mach: (alpha [deg] of max L/D, max L/D) over alpha > 0 of the grid."""
        return max_lift_to_drag(self.alpha_deg, self.cl, self.cd)


def friction_drag(geom: AeroGeometry, mach, reynolds_per_m,
                  roughness_m: float = fr.ROUGHNESS_SMOOTH_PAINT_M):
    """Zero-lift friction drag C_D,f on S_ref of wing (exposed), vertical tail and fuselage.

    Returns (total (nM,), {"wing", "vertical_tail", "fuselage"} -> (nM,)). Valid for the
    subsonic form factors (M cos(sweep) < 1); the supersonic model holds it at its
    subsonic value (thesis section 2.4.2).
    """
    m = np.atleast_1d(np.asarray(mach, float))
    re = np.broadcast_to(np.asarray(reynolds_per_m, float), m.shape)
    s_ref = geom.planform.area
    ex = fr.exposed_wing(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps,
                         0.5 * geom.body.diameter)
    tc_w = np.asarray(geom.thickness_to_chord, float)[ex.panel_index]
    ff_w = fr.lifting_surface_form_factor(tc_w, ex.quarter_chord_sweep, m[:, None])
    wing = fr.component_friction_drag(m, re, s_ref, ex.mac,
                                      fr.lifting_surface_wetted_area(ex.area, tc_w), ff_w,
                                      fr.Q_WING, roughness_m)
    vt = vertical_tail_properties(geom.vt_root_chord, geom.vt_tip_chord, geom.vt_span,
                                  geom.vt_le_sweep)
    ff_t = fr.lifting_surface_form_factor(geom.vt_thickness_to_chord, vt["quarter_chord_sweep"],
                                          m[:, None])
    tail = fr.component_friction_drag(
        m, re, s_ref, [vt["mac"]],
        [fr.lifting_surface_wetted_area(vt["area"], geom.vt_thickness_to_chord)], ff_t,
        fr.Q_TAIL, roughness_m)
    b = geom.body
    ff_b = fr.body_form_factor(b.length / b.diameter)
    body = fr.component_friction_drag(m, re, s_ref, [b.length], [b.wetted_area], [ff_b],
                                      fr.Q_BODY, roughness_m)
    parts = {"wing": wing, "vertical_tail": tail, "fuselage": body}
    return wing + tail + body, parts


def suction_sections(geom: AeroGeometry, n_per_panel: int = SUCTION_SECTIONS_PER_PANEL):
    """Spanwise sections of the exposed wing for K_T (Eq. 2.36-2.45): a dict of arrays."""
    y, x, c = panel_stations(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps)
    le = sweep_at_fraction(x, y, c, 0.0)
    te = sweep_at_fraction(x, y, c, 1.0)
    y_side = 0.5 * geom.body.diameter
    out = {k: [] for k in ("chord", "width", "le", "te", "tc", "rc", "eta")}
    for i in range(y.size - 1):
        lo, hi = max(y[i], y_side), y[i + 1]
        if hi <= lo:
            continue  # panel inside the fuselage: no leading edge in the flow
        edges = np.linspace(lo, hi, n_per_panel + 1)
        mid = 0.5 * (edges[:-1] + edges[1:])
        out["chord"].append(np.interp(mid, y, c))
        out["width"].append(np.diff(edges))
        for key, val in (("le", le[i]), ("te", te[i]), ("tc", geom.thickness_to_chord[i]),
                         ("rc", geom.le_radius_to_chord[i]), ("eta", geom.max_thickness_location[i])):
            out[key].append(np.full(n_per_panel, float(val)))
    return {k: np.concatenate(v) for k, v in out.items()}


def suction_fraction_table(geom: AeroGeometry, mach, alpha_rad, reynolds_per_m):
    """Wing K_T on the (Mach, alpha) grid (Eq. 2.36-2.45), shape (nM, nA).

    Callable for any Mach (supersonic use: Eq. 2.57-2.59); sections with a supersonic
    leading edge contribute K_T = 0.
    """
    m = np.atleast_1d(np.asarray(mach, float))
    a = np.atleast_1d(np.asarray(alpha_rad, float))
    sec = suction_sections(geom)
    re = np.broadcast_to(np.asarray(reynolds_per_m, float), m.shape)
    re_sec = re[:, None, None] * sec["chord"]  # (nM, 1, nS)
    return wing_suction_fraction(m[:, None], a[None, :], re_sec, sec["chord"], sec["width"],
                                 sec["le"], sec["te"], sec["tc"], sec["rc"], sec["eta"])


def subsonic_coefficients(geom: AeroGeometry, mach, alpha_deg, *,
                          backend: str | VortexLatticeBackend = "avl",
                          altitude_m: float = DEFAULT_REFERENCE_ALTITUDE_M,
                          reynolds_per_m=None, roughness_m: float = fr.ROUGHNESS_SMOOTH_PAINT_M,
                          cd0_factor: float = 1.0, cdi_factor: float = 1.0,
                          include_base_drag: bool = True,
                          backend_options: dict | None = None,
                          friction_source: str = "buildup") -> SubsonicResult:
    """CL and CD tables for 0 <= M < 1 (thesis Eq. 2.33-2.45, Fig. 2.9).

    ``mach`` (nM,) in [0, 1), ``alpha_deg`` (nA,). Reynolds number: see the module
    docstring (reference altitude ``altitude_m``, or ``reynolds_per_m`` given).
    ``cd0_factor`` / ``cdi_factor``: uncertainty factors of section 4.4.2 on the zero-lift
    and the lift-dependent drag. ``include_base_drag``: the case switch
    ``aero.include_base_drag`` (the same switch omits the supersonic base drag).
    """
    m = check_subsonic_mach(mach)
    a_deg = np.atleast_1d(np.asarray(alpha_deg, float))
    if a_deg.ndim != 1 or np.any(~np.isfinite(a_deg)) or np.any(np.abs(a_deg) >= 90.0):
        raise ValueError(f"angles of attack must be finite and within (-90, 90) deg, got {a_deg}")
    for name, f in (("cd0_factor", cd0_factor), ("cdi_factor", cdi_factor)):
        if not (np.isfinite(f) and 0.0 < f <= 10.0):
            raise ValueError(f"{name} = {f}: allowed range (0, 10]")
    if reynolds_per_m is None:
        re = reference_reynolds_per_m(m, altitude_m)
    else:
        re = np.broadcast_to(np.asarray(reynolds_per_m, float), m.shape).copy()
    be = get_backend(backend, **(backend_options or {})) if isinstance(backend, str) else backend
    polar = be.polar(geom, m)
    alpha = np.radians(a_deg)
    cl = polar.cl0[:, None] + polar.cl_alpha[:, None] * alpha[None, :]
    cdi_p = polar.k_induced[:, None] * cl**2
    cd_f, parts = friction_drag(geom, m, re, roughness_m)
    if friction_source == "vspaero":  # VSPAERO's own CDo; the build-up's fuselage part stays
        if "cd_friction" not in polar.info:  # the forebody drag of the base-drag estimate
            raise ValueError("aero.friction_source = 'vspaero' needs the VSPAERO back end's friction")
        cd_f = np.asarray(polar.info["cd_friction"], float)
    cd_b = base_drag_from_friction(geom, m, parts["fuselage"]) if include_base_drag \
        else np.zeros_like(m)
    cd0 = cd0_factor * (cd_f + cd_b)
    k_t = suction_fraction_table(geom, m, alpha, re)
    lift_dep = drag_with_suction(0.0, cl, alpha[None, :], cdi_p, k_t)  # Eq. 2.34 minus C_D0
    cd = cd0[:, None] + cdi_factor * lift_dep
    for name, arr in (("CL", cl), ("CD", cd)):
        if not np.all(np.isfinite(arr)):
            import openmdao.api as om
            raise om.AnalysisError(f"subsonic {name} table has non-finite entries")
    return SubsonicResult(mach=m, alpha_deg=a_deg, cl=cl, cd=cd, cd0=cd0, cd_friction=cd_f,
                          cl_alpha=polar.cl_alpha, cl0=polar.cl0, k_induced=polar.k_induced,
                          K_T=k_t, reynolds_per_m=re, s_ref=polar.s_ref,
                          cd_friction_parts=parts, info=dict(polar.info), cd_base=cd_b)


def base_drag_from_friction(geom: AeroGeometry, mach, cd_fuselage_friction):
    """Subsonic base drag on S_ref of the flat fuselage base (Hoerner, see base_drag.py).

    The forebody drag of Hoerner's correlation is the fuselage's friction + form drag
    (``cd_fuselage_friction``, on S_ref, per Mach) referred to the body frontal area: the
    fuselage boundary layer is the one that reaches the base. The wing's own wake leaves
    at its trailing edge and is not counted (it would lower the estimate by ~25 %).
    """
    b = geom.body
    s_ref = geom.planform.area
    frontal = 0.25 * np.pi * b.diameter**2
    cd_fb = np.asarray(cd_fuselage_friction, float) * s_ref / frontal
    return subsonic_base_drag(mach, b.base_area, s_ref, cd_fb)


def backend_options_from_case(aero_cfg) -> dict:
    """Constructor options of the configured back end from the case's ``[aero]`` table
    (the wing placement is part of the geometry, :class:`AeroGeometry`)."""
    if aero_cfg.backend == "avl":
        from .avl import AVLMesh
        return {"mesh": AVLMesh(aero_cfg.vlm_wing_chordwise, aero_cfg.vlm_wing_spanwise,
                                aero_cfg.vlm_body_chordwise, aero_cfg.vlm_body_spanwise)}
    return {"wing_spanwise": aero_cfg.vsp_wing_spanwise, "wing_chordwise": aero_cfg.vsp_wing_chordwise,
            "nose_chordwise": aero_cfg.vsp_nose_chordwise, "wake_iterations": aero_cfg.vsp_wake_iterations,
            "friction": "vspaero" if aero_cfg.friction_source == "vspaero" else "project",
            "reference_altitude_m": aero_cfg.reference_altitude_m}


def subsonic_options_from_case(aero_cfg) -> dict:
    """Keyword arguments of :func:`subsonic_coefficients` that the case's ``[aero]`` table sets."""
    return {"backend": aero_cfg.backend, "backend_options": backend_options_from_case(aero_cfg),
            "altitude_m": aero_cfg.reference_altitude_m, "roughness_m": aero_cfg.surface_roughness_m,
            "include_base_drag": aero_cfg.include_base_drag, "friction_source": aero_cfg.friction_source}
