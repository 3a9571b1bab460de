"""Zero-lift drag C_D0(M) of the whole vehicle by component build-up, one code path for any Mach.

    C_D0 = sum_c C_f,c S_wet,c / S_ref                      friction, per wetted component
         + sum_c C_f,c (FF_c Q_c - 1) w(M) S_wet,c / S_ref  form and interference
         + f_exc x (friction + form)                         excrescences, protuberances, leakage
         + sum_b C_D,base,b(M) A_b / S_ref                   every base (3-D and 2-D)
         + C_D,transonic(M) + C_D,wave(M)                    drag rise and supersonic wave drag
         + C_D,bluntness(M)                                  blunt nose and round leading edges

Components: the exposed wing (panel by panel), every tail surface of ``geom.tail_surfaces``
(each x its ``count``), the fuselage and every fairing (x ``count``).

- Friction (:func:`tsto_mdo.physics.friction.compressible_skin_friction`): turbulent flat plate
  by the Sommer & Short reference-temperature method (NACA TN 3391), adiabatic wall, at every
  Mach; Reynolds number on each component's length (wing and tail: mean aerodynamic chord;
  bodies: length), capped at Raymer's roughness cut-off (Eq. 12.28/12.29, continuous form).
  Not held at its subsonic value above M 1 (as thesis section 2.4.2 did).
- Wetted areas: thin surfaces Raymer Eq. 7.11, S_exp (1.977 + 0.52 t/c); bodies their own.
- Form factors: round-nosed ('naca') sections Shevell (Fundamentals of Flight, Eq. 11.5);
  sharp sections ('diamond', 'wedge') the thickness term of Raymer Eq. 12.30 with (x/c)_m the
  maximum-thickness station (1 for a wedge) (see :func:`~tsto_mdo.physics.friction.sharp_section_form_factor`);
  fuselage and fairings Raymer Eq. 12.31 on their fineness ratio (fairing: length over the
  diameter of a circle of its frontal area). Shevell's factor is evaluated at
  min(M, 0.8/cos L_c/4) (its supervelocity term diverges as M cos L -> 1; the drag rise above is
  the transonic part's).
- Interference Q (Raymer 12.5.5): wing-body 1.0 (filleted), tails 1.04, fuselage 1.0,
  fairings 1.5 (nacelle or store mounted directly on the fuselage).
- Supersonic: Raymer's supersonic build-up (section 12.6) takes the flat-plate friction
  without form and interference factors (the thickness pressure drag is then the wave drag);
  the excess FF Q - 1 is faded out by the weight w(M) = 1 - smoothstep((M - 1)/0.2): 1 up to
  M 1, 0 from M 1.2, continuous.
- Excrescences: ``geom.excrescence_fraction`` x (friction + form): Raymer 12.5.7 leakage and
  protuberance drag, a percentage of the parasite drag (recommended default: 0.05, see
  :data:`RECOMMENDED_EXCRESCENCE_FRACTION`).
- Bases (:mod:`tsto_mdo.physics.base_drag`): fuselage base and fairing bases are 3-D bases
  (Hoerner 0.029/sqrt(C_D,fb) subsonic with the M^2 rise to 0.25 at M 1, Fleeman 0.25/M
  above); blunt trailing edges of tail surfaces (``base_thickness_to_chord`` > 0: wedge fins,
  body flaps) are 2-D bases (Hoerner 0.135/C_D,fb^(1/3) subsonic, Chapman-Korst theory
  supersonic), all bounded by the vacuum base pressure. The forebody drag C_D,fb of each base
  is its own component's friction + form drag (fuselage: on its frontal area; fairing: on its
  frontal area; surface: on its base area). ``powered=True``: the nozzle exit area is taken
  out of the fuselage base, the annulus keeps the power-off base pressure (Fleeman).
- Transonic rise and wave drag (:mod:`tsto_mdo.physics.wave_drag`): drag-divergence Mach from
  the Korn equation with sweep for the wing (kappa 0.87, t/c and c/4 sweep area-weighted,
  C_L = 0), at most ``mach_dd_max`` (0.95: for a highly swept wing the Korn value passes 1 and
  the body's own drag rise sets the onset); M_cr by Lock; Lock's 20 (M - M_cr)^4 (on the wing
  planform area) up to M_dd, then a cubic Hermite fairing to the supersonic wave drag at
  M 1.05 (Raymer Fig. 12.32 construction). Supersonic (``wave_drag_area``, see
  :mod:`tsto_mdo.physics.wave_drag`): by default Raymer's method (Eq. 12.44-12.45: E_WD x the
  Sears-Haack drag area of the vehicle's A_max and length x his Mach/sweep factor, E_WD = 2.0,
  the middle of his "typical" 1.8-2.2), held at its M 1.2 value from M 1 to 1.2; "mean"/"max":
  thesis Eq. 2.48-2.51 as printed, held at its peak between M 1 and the peak Mach (Eq. 2.49).
  Both on the area distribution of body + exposed wing + every tail surface (x count) +
  fairings, and held above ``wave_drag_mach_hold``. The wave part is the supersonic value
  weighted by the Hermite weight of the fairing (0 at M_dd, 1 from M 1.05); the transonic part
  is the rest of the faired curve (>= 0, 0 from M 1.05).
- Bluntness (:mod:`tsto_mdo.physics.bluntness`): the stagnation-pressure drag of round leading
  edges and of a blunt nose cap, modified Newtonian (Anderson, *Hypersonic and High-Temperature
  Gas Dynamics*, ch. 3): every exposed wing panel's edge (its ``le_radius_to_chord``) and every
  tail surface's (NACA radius 1.1019 (t/c)^2 for 'naca' sections, 0 for 'diamond'/'wedge';
  Abbott & von Doenhoff, *Theory of Wing Sections*, ch. 6), (2/3) C_p,max(M_n) cos^3 L on
  2 r x the edge length, M_n = M cos L; the nose (``geom.nose_radius``, 0 = the sharp tangent
  ogive of Eq. 2.16) C_p,max/2 on pi r_n^2. Zero for a normal Mach number below 1, faded in by
  a smoothstep up to M_n 1.2 (continuous).
  Not counted twice: the wave drag is the slender-body (linear-theory) thickness drag of the
  area distribution, small slopes and pointed ends, with no term for a face at 90 deg to the
  flow; the bluntness part is that face's stagnation drag, on its frontal area alone (Raymer's
  E_WD is calibrated on aircraft with pointed noses and sharp or small-radius edges; for such
  an edge the overlap is the small-radius drag itself, a bounded double count). Subsonic, the
  edge's pressure is recovered and its viscous remainder is in the form factor, whose excess
  fades out over M 1-1.2 as the bluntness part fades in over M_n 1-1.2.

Every part is continuous in Mach. SI units; coefficients on ``geom.s_ref``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics import base_drag as bd
from ..physics import bluntness as bl
from ..physics import friction as fr
from ..physics.wave_drag import (TRANSONIC_JOIN_MACH, area_rule_inputs, korn_drag_divergence_mach,
                                 lock_critical_mach, transonic_wave_drag, vehicle_area_distribution,
                                 vehicle_wave_drag)
from .geometry import AeroGeometry

RECOMMENDED_EXCRESCENCE_FRACTION = 0.05  # Raymer 12.5.7: 2-5 % of parasite drag (jet transports, bombers)
FORM_FACTOR_FADE_START = 1.0  # Mach where the form/interference excess starts to fade (Raymer 12.6)
FORM_FACTOR_FADE_END = 1.2  # ... and is gone
SHEVELL_NORMAL_MACH_LIMIT = 0.8  # Shevell's factor is evaluated at M cos(L_c/4) <= 0.8
MACH_DD_MAX = 0.95  # onset cap of the transonic drag rise (slender bodies, highly swept wings)
HOERNER_3D_FOREBODY_RANGE = (0.0101, 0.999)  # the range of Hoerner's 3-D correlation (base_drag.py)


@dataclass(frozen=True)
class ZeroLiftDrag:
    """C_D0(M) on ``s_ref`` and its parts (each (nM,)); ``total`` = the sum of ``parts``.

    Part names: ``friction:<component>`` (wing, vertical_tail, <role>[_k], fuselage,
    fairing:<name>), ``form_interference``, ``excrescence``, ``base:<base>`` (fuselage,
    <surface>, fairing:<name>), ``transonic``, ``wave``, ``bluntness`` (its split by
    component in ``info["bluntness"]``).
    """
    mach: np.ndarray
    total: np.ndarray
    parts: dict[str, np.ndarray]
    s_ref: float
    info: dict = field(default_factory=dict)

    def group(self, prefix: str) -> np.ndarray:
        """Sum of every part whose name starts with ``prefix`` (e.g. "friction", "base")."""
        out = np.zeros_like(self.total)
        for k, v in self.parts.items():
            if k.startswith(prefix):
                out = out + v
        return out

    @property
    def friction(self) -> np.ndarray:
        return self.group("friction:")

    @property
    def base(self) -> np.ndarray:
        return self.group("base:")


@dataclass(frozen=True)
class _Wetted:
    """One wetted component: per-element lengths and wetted areas, FF(M) (nM, nE), Q, fade."""
    name: str
    lengths: np.ndarray
    wetted: np.ndarray
    form_factor: np.ndarray
    interference: float


def form_factor_weight(mach):
    """w(M): 1 up to M 1, smoothstep to 0 at M 1.2 (the form/interference excess fades out)."""
    t = np.clip((np.asarray(mach, float) - FORM_FACTOR_FADE_START)
                / (FORM_FACTOR_FADE_END - FORM_FACTOR_FADE_START), 0.0, 1.0)
    return 1.0 - t * t * (3.0 - 2.0 * t)


def _surface_name(surfaces, i):
    if i == 0:
        return "vertical_tail"
    role = surfaces[i].role
    same = [k for k in range(1, len(surfaces)) if surfaces[k].role == role]
    return role if len(same) == 1 else f"{role}_{same.index(i) + 1}"


def _section_form_factor(section, tc, xm, qc_sweep, m):
    if section == "naca":
        m_ff = np.minimum(m, SHEVELL_NORMAL_MACH_LIMIT / np.cos(qc_sweep))
        return fr.lifting_surface_form_factor(tc, qc_sweep, m_ff)
    if section == "diamond":
        return np.broadcast_to(fr.sharp_section_form_factor(tc, xm), m.shape)
    if section == "wedge":
        return np.broadcast_to(fr.sharp_section_form_factor(tc, 1.0), m.shape)
    raise ValueError(f"lifting-surface section {section!r}: allowed 'naca', 'diamond', 'wedge'")


def _wetted_components(geom: AeroGeometry, m: np.ndarray) -> list[_Wetted]:
    b = geom.body
    out = []
    ex = fr.exposed_wing(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps, 0.5 * b.diameter)
    tc_w = np.asarray(geom.thickness_to_chord, float)[ex.panel_index]
    m_ff = np.minimum(m[:, None], SHEVELL_NORMAL_MACH_LIMIT / np.cos(ex.quarter_chord_sweep))
    out.append(_Wetted("wing", ex.mac, fr.lifting_surface_wetted_area(ex.area, tc_w),
                       fr.lifting_surface_form_factor(tc_w, ex.quarter_chord_sweep, m_ff), fr.Q_WING))
    surfaces = geom.tail_surfaces
    for i, s in enumerate(surfaces):
        height = s.span * (0.5 if s.mirrored else 1.0)
        qc = np.arctan(np.tan(s.le_sweep) - 0.25 * (s.root_chord - s.tip_chord) / height)
        mac = 2.0 / 3.0 * (s.root_chord**2 + s.root_chord * s.tip_chord + s.tip_chord**2) \
            / (s.root_chord + s.tip_chord)
        ff = _section_form_factor(s.section, s.thickness_to_chord, s.max_thickness_location, qc, m)
        out.append(_Wetted(_surface_name(surfaces, i), np.array([mac]),
                           np.array([fr.lifting_surface_wetted_area(s.planform_area, s.thickness_to_chord)]),
                           np.asarray(ff, float)[:, None], fr.Q_TAIL))
    ff_b = fr.body_form_factor(b.length / b.diameter)
    out.append(_Wetted("fuselage", np.array([b.length]), np.array([b.wetted_area]),
                       np.full((m.size, 1), ff_b), fr.Q_BODY))
    for f in geom.fairings:
        d_eq = np.sqrt(4.0 * f.frontal_area / np.pi)
        out.append(_Wetted(f"fairing:{f.name}", np.array([f.length]), np.array([f.wetted_area * f.count]),
                           np.full((m.size, 1), fr.body_form_factor(f.length / d_eq)), fr.Q_FAIRING))
    return out


def _bluntness_drag_areas(geom: AeroGeometry, m: np.ndarray) -> dict[str, np.ndarray]:
    """D/q [m^2] per Mach of every round leading edge (exposed wing panels, each tail surface x
    count) and of the nose cap; the edges' radius scales with the local chord."""
    b = geom.body
    out = {}
    ex = fr.exposed_wing(geom.root_chords, geom.tip_chords, geom.spans, geom.le_sweeps, 0.5 * b.diameter)
    k_w = np.asarray(geom.le_radius_to_chord, float)[ex.panel_index]
    sweep_w = np.asarray(geom.le_sweeps, float)[ex.panel_index]
    out["wing"] = sum(bl.leading_edge_drag_area(m, a, k, lam) for a, k, lam in zip(ex.area, k_w, sweep_w))
    surfaces = geom.tail_surfaces
    for i, s in enumerate(surfaces):
        k = bl.section_leading_edge_radius_to_chord(s.section, s.thickness_to_chord)
        out[_surface_name(surfaces, i)] = bl.leading_edge_drag_area(m, s.planform_area, k, s.le_sweep)
    r_n = float(geom.nose_radius)
    if not (np.isfinite(r_n) and 0.0 <= r_n <= 0.5 * b.diameter):
        raise ValueError(f"nose radius {r_n} m: allowed [0, the fuselage radius {0.5 * b.diameter:.3f} m]")
    out["nose"] = bl.hemisphere_drag_coefficient(m) * np.pi * r_n**2
    return out


def _friction_and_form(c: _Wetted, m, re, s_ref, roughness):
    re_l = re[:, None] * c.lengths[None, :]
    re_l = np.minimum(re_l, fr.cutoff_reynolds(c.lengths[None, :], roughness, m[:, None]))
    cf = fr.compressible_skin_friction(re_l, m[:, None])
    friction = np.sum(cf * c.wetted, axis=1) / s_ref
    excess = (c.form_factor * c.interference - 1.0) * form_factor_weight(m)[:, None]
    return friction, np.sum(cf * excess * c.wetted, axis=1) / s_ref


def zero_lift_drag(geom: AeroGeometry, mach, reynolds_per_m, *, roughness_m: float = fr.ROUGHNESS_SMOOTH_PAINT_M,
                   include_base_drag: bool = True, powered: bool = False, nozzle_exit_area: float = 0.0,
                   excrescence_fraction: float | None = None, drag_divergence_mach: float | None = None,
                   mach_dd_max: float = MACH_DD_MAX, wave_drag_area: str = "raymer",
                   wave_drag_mach_hold: float = 8.0) -> ZeroLiftDrag:
    """Zero-lift drag build-up of ``geom`` on the Mach grid ``mach`` (nM,), any Mach 0.05-20+.

    ``reynolds_per_m``: unit Reynolds number per Mach (scalar or (nM,)) [1/m];
    ``roughness_m``: equivalent sand roughness of the cut-off Reynolds number;
    ``include_base_drag``: the case switch (False: every base part is zero);
    ``powered``/``nozzle_exit_area`` [m^2]: engines running, the exits taken out of the
    fuselage base (power-off base drag for the glide: ``powered=False``, the tables' case);
    ``excrescence_fraction``: overrides ``geom.excrescence_fraction``;
    ``drag_divergence_mach``: overrides the Korn estimate (capped at ``mach_dd_max``);
    ``wave_drag_area``/``wave_drag_mach_hold``: the case's wave-drag options ("raymer": Raymer
    Eq. 12.44-12.45; "mean"/"max": thesis Eq. 2.48).
    """
    m, re, f_exc = _checked_conditions(geom, mach, reynolds_per_m, excrescence_fraction)
    s_ref = geom.s_ref
    parts: dict[str, np.ndarray] = {}  # in the order of their sum (the total's rounding)
    profile = _friction_parts(geom, m, re, s_ref, roughness_m, f_exc, parts)
    info: dict = {"base_area": {}, "cd_base0": {}}
    _base_parts(geom, m, profile, powered, nozzle_exit_area, include_base_drag, parts, info)
    wave_info = _wave_parts(geom, m, drag_divergence_mach, mach_dd_max, wave_drag_area, wave_drag_mach_hold, parts)
    # bluntness: round leading edges and a blunt nose cap (stagnation drag, modified Newtonian)
    blunt = _bluntness_drag_areas(geom, m)
    parts["bluntness"] = sum(blunt.values()) / s_ref
    info["bluntness"] = {k: v / s_ref for k, v in blunt.items()}

    total = sum(parts.values())
    info.update(wave_info)
    info.update({"excrescence_fraction": f_exc, "powered": powered, "nozzle_exit_area": nozzle_exit_area})
    if not np.all(np.isfinite(total)):
        raise FloatingPointError("zero-lift drag build-up is not finite")  # a bug, not an input error
    return ZeroLiftDrag(mach=m, total=total, parts=parts, s_ref=s_ref, info=info)


def _checked_conditions(geom: AeroGeometry, mach, reynolds_per_m, excrescence_fraction):
    """The Mach grid (nM,), the unit Reynolds numbers on it and the excrescence fraction,
    each refused with a ValueError outside its domain."""
    m = np.atleast_1d(np.asarray(mach, float))
    if m.ndim != 1 or np.any(~np.isfinite(m)) or np.any(m <= 0.0):
        raise ValueError(f"Mach grid must be 1-D, finite and > 0, got {m}")
    re = np.broadcast_to(np.asarray(reynolds_per_m, float), m.shape).astype(float)
    if np.any(~np.isfinite(re)) or np.any(re <= 0.0):
        raise ValueError("unit Reynolds numbers must be finite and > 0")
    f_exc = geom.excrescence_fraction if excrescence_fraction is None else excrescence_fraction
    if not (np.isfinite(f_exc) and 0.0 <= f_exc <= 1.0):
        raise ValueError(f"excrescence fraction = {f_exc}: allowed [0, 1]")
    return m, re, f_exc


def _friction_parts(geom: AeroGeometry, m, re, s_ref, roughness_m, f_exc, parts) -> dict:
    """Friction per wetted component, form and interference, excrescences: added to ``parts``;
    returns friction + form per component (the forebody drag of its base)."""
    form = np.zeros_like(m)
    profile = {}
    for c in _wetted_components(geom, m):
        f, x = _friction_and_form(c, m, re, s_ref, roughness_m)
        parts[f"friction:{c.name}"] = f
        form = form + x
        profile[c.name] = f + x
    parts["form_interference"] = form
    parts["excrescence"] = f_exc * sum(profile.values())
    return profile


def _base_parts(geom: AeroGeometry, m, profile, powered, nozzle_exit_area, include_base_drag, parts, info):
    """Every base's drag (fuselage, blunt surface trailing edges, fairings) added to ``parts``,
    its area and zero-Mach coefficient to ``info``."""
    s_ref, body = geom.s_ref, geom.body
    frontal = 0.25 * np.pi * body.diameter**2
    a_fus = bd.powered_base_area(body.base_area, nozzle_exit_area) if powered else body.base_area
    cd_fb = np.clip(profile["fuselage"] * s_ref / frontal, *HOERNER_3D_FOREBODY_RANGE)
    c0 = bd.hoerner_base_drag_coefficient(cd_fb)
    bases = {"fuselage": (bd.base_drag_coefficient_3d(m, c0), a_fus, c0)}
    surfaces = geom.tail_surfaces
    for i, s in enumerate(surfaces):
        if s.base_area > 0.0:
            name = _surface_name(surfaces, i)
            c0 = bd.hoerner_2d_base_drag_coefficient(profile[name] * s_ref / s.base_area)
            bases[name] = (bd.base_drag_coefficient_2d(m, c0), s.base_area, c0)
    for f in geom.fairings:
        if f.base_area > 0.0:
            name = f"fairing:{f.name}"
            ratio = min(np.sqrt(f.base_area / f.frontal_area), 1.0)
            cd_fb = np.clip(profile[name] / f.count * s_ref / f.frontal_area, *HOERNER_3D_FOREBODY_RANGE)
            c0 = bd.hoerner_base_drag_coefficient(cd_fb, ratio)
            bases[name] = (bd.base_drag_coefficient_3d(m, c0), f.base_area * f.count, c0)
    for name, (cdb, area, c0) in bases.items():
        parts[f"base:{name}"] = cdb * area / s_ref if include_base_drag else np.zeros_like(m)
        info["base_area"][name] = area
        info["cd_base0"][name] = c0


def _wave_parts(geom: AeroGeometry, m, drag_divergence_mach, mach_dd_max, wave_drag_area, wave_drag_mach_hold,
                parts) -> dict:
    """Transonic drag rise and supersonic wave drag of the vehicle's area distribution, added to
    ``parts``; returns the figures of ``info`` (drag-divergence Mach, area-rule inputs)."""
    s_ref, pf = geom.s_ref, geom.planform
    x, area = vehicle_area_distribution(geom.body, geom, wing_apex_x=geom.wing_apex_x)
    a_l, v_r, a_max, length = area_rule_inputs(x, area, wave_drag_area)
    m_dd = (float(korn_drag_divergence_mach(pf.thickness_to_chord, pf.quarter_chord_sweep))
            if drag_divergence_mach is None else float(drag_divergence_mach))
    m_dd = min(m_dd, mach_dd_max)
    wave_sup = vehicle_wave_drag(np.maximum(m, 1.0), s_ref, x, area, pf.le_sweep, wave_drag_area,
                                 wave_drag_mach_hold)
    wave_join = float(vehicle_wave_drag(TRANSONIC_JOIN_MACH, s_ref, x, area, pf.le_sweep,
                                        wave_drag_area, wave_drag_mach_hold))
    # Lock's rise is on the wing planform area: W on S_ref = (S_w/S_ref) Lock + fairing
    scale = pf.area / s_ref
    w, weight = transonic_wave_drag(m, m_dd, wave_join / scale)
    above = m >= TRANSONIC_JOIN_MACH
    parts["wave"] = np.where(above, wave_sup, weight * wave_join)
    parts["transonic"] = np.where(above, 0.0, np.maximum(scale * w - weight * wave_join, 0.0))
    return {"drag_divergence_mach": m_dd, "critical_mach": float(lock_critical_mach(m_dd)),
            "area_to_length": a_l, "real_volume": v_r, "max_area": a_max, "length": length}
