"""CL(Mach, alpha) and CD(Mach, alpha) tables the trajectories fly on (thesis section 2.4).

One lift model on the whole Mach grid (the case's ``aero.mach_subsonic`` + ``aero.mach_supersonic``):
:func:`tsto_mdo.aero.lift.lift_coefficients` gives C_L and the lift-dependent drag C_Di,
vortex lattice up to M 0.85, a C1 transonic bridge to M 1.2, the wing-body-tail supersonic /
hypersonic model above (see that module). The zero-lift drag comes from :func:`_zero_lift`
(per Mach, on ``geom.s_ref``): the component build-up of :mod:`tsto_mdo.aero.drag_buildup`
(compressible friction, form and interference, excrescences, every base, transonic rise and
wave drag of the whole area distribution), one code path on both sides of M 1. The tables are
power-off (the glide back); ``extra["cd_plume_relief"]`` is the base drag the exhaust plume
takes away in powered flight, which the first-stage flight subtracts while thrusting.

Uncertainty (sections 4.4.2-4.4.3): multiplicative factors on CD0 and CDi, the subsonic ones
on the rows below M 1, the supersonic ones above; a factor on the base drag (every base, the
plume relief with it) inside CD0; a factor on the hypersonic lift, C_L x (1 + (f - 1) w(M))
with w the Mach weight of the Newtonian model (0 below M 3, 1 from M 5,
tsto_mdo.physics.shock_expansion), where the validation errors of C_L_alpha grow
(reports/validation.md, Shuttle Orbiter above M 6).

The thesis's logistic bridging arrow wing -> Newtonian (Eq. 2.63-2.66) and its friction held
above M 1 (section 2.4.2) are no longer models of the table: their case keys are refused
(tsto_mdo.case.REMOVED_KEYS).

Tables are cached in-process per (geometry, aero settings, uncertainty) so that repeated
model evaluations with an unchanged planform do not rebuild them.
"""
from __future__ import annotations

import time
from collections import OrderedDict

import numpy as np

from ..case import check_mach_grids
from .backend import get_backend
from .geometry import AeroGeometry, aero_geometry_from_case
from .lift import MACH_SUBSONIC_END, MACH_SUPERSONIC_START, lift_coefficients, vlm_mach_numbers
from ..physics.base_drag import powered_base_area
from ..physics.shock_expansion import NEWTON_MACH_FULL, NEWTON_MACH_START, smoothstep
from .drag_buildup import zero_lift_drag
from .subsonic import backend_options_from_case, reference_reynolds_per_m
from .table import AeroTable

_CACHE: OrderedDict[str, AeroTable] = OrderedDict()
_CACHE_SIZE = 32


def alpha_grid(config_aero) -> np.ndarray:
    """Alpha grid [deg] from alpha_min_deg to alpha_max_deg by alpha_step_deg, 0 included."""
    lo, hi, step = config_aero.alpha_min_deg, config_aero.alpha_max_deg, config_aero.alpha_step_deg
    n_neg = int(np.floor(-lo / step + 1e-9))
    n_pos = int(np.floor(hi / step + 1e-9))
    a = step * np.arange(-n_neg, n_pos + 1, dtype=float)
    if a[0] > lo + 1e-9:
        a = np.concatenate([[lo], a])
    if a[-1] < hi - 1e-9:
        a = np.concatenate([a, [hi]])
    return a


def mach_grids(config_aero) -> tuple[np.ndarray, np.ndarray]:
    sub = np.asarray(config_aero.mach_subsonic, float)
    sup = np.asarray(config_aero.mach_supersonic, float)
    check_mach_grids(sub, sup)  # the loader's rule, again for configs built in code
    return sub, sup


def clear_cache() -> None:
    _CACHE.clear()


def _zero_lift(geom: AeroGeometry, mach, config_aero, polar=None) -> dict:
    """Zero-lift drag per Mach on ``geom.s_ref``, before the uncertainty factors: dict of (nM,)
    ``cd0`` and its parts ``cd_friction`` (friction, form, interference, excrescences),
    ``cd_wave`` (transonic rise + supersonic wave drag), ``cd_base`` (every base) and
    ``cd_bluntness`` (round leading edges and a blunt nose), from the
    build-up of :func:`tsto_mdo.aero.drag_buildup.zero_lift_drag` at the case's reference
    Reynolds condition (one code path on both sides of M 1); power off (:func:`plume_relief`
    gives what the engines' plume takes away).

    ``aero.friction_source = "vspaero"``: below M 1 VSPAERO's own viscous drag (friction and
    form of the wetted vehicle, read from ``polar``) replaces the build-up's friction, form and
    excrescence parts; its rows join the build-up's at M 1 with whatever step the two methods'
    difference makes there (an option for comparing with the thesis's method, not the default).
    """
    m = np.atleast_1d(np.asarray(mach, float))
    re = reference_reynolds_per_m(m, config_aero.reference_altitude_m)
    zl = zero_lift_drag(geom, m, re, roughness_m=config_aero.surface_roughness_m,
                        include_base_drag=config_aero.include_base_drag,
                        wave_drag_area=config_aero.wave_drag_area,
                        wave_drag_mach_hold=config_aero.wave_drag_mach_hold)
    viscous = zl.friction + zl.parts["form_interference"] + zl.parts["excrescence"]
    if config_aero.friction_source == "vspaero":
        if polar is None or "cd_friction" not in polar.info:
            raise ValueError("aero.friction_source = 'vspaero' needs the VSPAERO back end's friction")
        f_all = np.asarray(polar.info["cd_friction"], float) * polar.s_ref / geom.s_ref
        sub = m < 1.0
        viscous = viscous.copy()
        viscous[sub] = [f_all[np.flatnonzero(np.isclose(polar.mach, x, rtol=0, atol=1e-12))[0]] for x in m[sub]]
    out = {"cd_friction": viscous, "cd_wave": zl.parts["transonic"] + zl.parts["wave"], "cd_base": zl.base,
           "cd_bluntness": zl.parts["bluntness"]}
    out["cd0"] = out["cd_friction"] + out["cd_wave"] + out["cd_base"] + out["cd_bluntness"]
    out["parts"] = zl.parts
    return out


def plume_relief(geom: AeroGeometry, cd_base_fuselage):
    """Base drag the exhaust plume takes away while thrusting (Fleeman's power-on rule, the
    build-up's ``powered`` case): the nozzle exits' share of the power-off fuselage base drag.
    Only the fuselage base changes with the rule, so the build-up need not run twice."""
    left = powered_base_area(geom.body.base_area, geom.nozzle_exit_area)  # refuses exits too large
    share = 1.0 - left / geom.body.base_area if geom.body.base_area > 0 else 0.0
    return share * np.asarray(cd_base_fuselage, float)


def build_aero_table(geom: AeroGeometry, config_aero, uncertainty, *, use_cache: bool = True) -> AeroTable:
    """Whole-vehicle table on the case's Mach x alpha grid (coefficients on ``geom.s_ref``).

    The one builder of the aero tables: the mission's Aerodynamics component, ``tsto aero``
    and the studies all call it. ``config_aero``: :class:`tsto_mdo.case.Aero` (back end,
    mesh, Reynolds reference altitude, roughness, grids); ``uncertainty``:
    :class:`tsto_mdo.case.Uncertainty`; the wing placement is ``geom.wing_root_te_to_base``.
    ``extra`` holds the zero-lift build-up per Mach (``cd0``, ``cd_friction``, ``cd_wave``,
    ``cd_base``; factors applied to ``cd0`` only), ``cl_alpha`` [1/rad] and ``cl0``, the
    suction fraction ``k_t``, the wing's Newtonian share ``weight_newton``, the regime of
    each row, the bridge ends, the timings and the polar's cache counts (``polar_cache``).
    """
    key = geom.fingerprint(config_aero, uncertainty)
    if use_cache and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    m_sub, m_sup = mach_grids(config_aero)
    mach = np.concatenate([m_sub, m_sup])
    alpha = alpha_grid(config_aero)
    t0 = time.perf_counter()
    vlm_m = vlm_mach_numbers(mach)
    if config_aero.friction_source == "vspaero":  # its friction on every subsonic row
        vlm_m = np.unique(np.concatenate([vlm_m, m_sub]))
    polar = get_backend(config_aero.backend, **backend_options_from_case(config_aero)).polar(geom, vlm_m)
    t1 = time.perf_counter()
    lift = lift_coefficients(geom, mach, alpha, altitude_m=config_aero.reference_altitude_m, polar=polar)
    t2 = time.perf_counter()
    zl = _zero_lift(geom, mach, config_aero, polar)
    t3 = time.perf_counter()
    sub = mach < 1.0
    f0 = np.where(sub, uncertainty.cd0_subsonic, uncertainty.cd0_supersonic)
    fi = np.where(sub, uncertainty.cdi_subsonic, uncertainty.cdi_supersonic)
    f_base = uncertainty.base_drag
    cd0 = f0 * (zl["cd0"] + (f_base - 1.0) * zl["cd_base"])
    cd = cd0[:, None] + fi[:, None] * lift.cdi
    w_hyp = smoothstep((mach - NEWTON_MACH_START) / (NEWTON_MACH_FULL - NEWTON_MACH_START))
    cl = lift.cl * (1.0 + (uncertainty.hypersonic_lift - 1.0) * w_hyp)[:, None]
    extra = {
        "mach_split": 1.0,
        "mach_subsonic_end": MACH_SUBSONIC_END, "mach_supersonic_start": MACH_SUPERSONIC_START,
        "cd0": cd0, "cd_friction": zl["cd_friction"], "cd_wave": zl["cd_wave"], "cd_base": zl["cd_base"],
        "cd_bluntness": zl["cd_bluntness"],
        "cd0_parts": zl["parts"],
        # powered flight: the base drag the exhaust plume takes away (subtracted while thrusting)
        "cd_plume_relief": f0 * f_base * plume_relief(geom, zl["parts"]["base:fuselage"]),
        "cl_alpha": lift.cl_alpha, "cl0": lift.cl0, "k_t": lift.k_t,
        "notch_ratio": lift.notch_ratio, "weight_newton": lift.weight_newton,
        "regime": lift.regime, "vlm_mach": lift.vlm_mach,
        "timing_s": {"lattice": t1 - t0, "lift": t2 - t1, "zero_lift": t3 - t2},
        "polar_cache": polar.info.get("polar_cache", {}),  # rows from memory / disk / solved
    }
    table = AeroTable(mach=mach, alpha_deg=alpha, cl=cl, cd=cd, s_ref=geom.s_ref, extra=extra)
    if np.any(table.cd <= 0.0):
        raise ValueError("aero table has non-positive drag coefficients")
    if use_cache:
        _CACHE[key] = table
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return table


def build_aero_table_from_case(config, body, **kwargs) -> AeroTable:
    """Table of a case config's first stage with the fuselage ``body`` (a BodyShape)."""
    return build_aero_table(aero_geometry_from_case(config, body), config.aero, config.uncertainty,
                            **kwargs)
