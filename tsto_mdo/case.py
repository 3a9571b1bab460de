"""Case files: TOML -> validated, frozen, typed configuration (docs/case_file.md).

Keys carry their unit in the name (``_kg``, ``_m``, ``_deg``, ``_kN``, ``_MPa``...).
A case may name ``extends = "other.toml"`` (relative to the file naming it); tables
merge key by key, arrays of tables are replaced whole. One exception: a file that sets
``upper_stage.guidance`` to "optimal" or "dymos" and no steering steps of its own does not
inherit the extended case's ``[[upper_stage.steering]]`` (that mode flies none), so
switching guidance is one key (:func:`_inherited_steps_unused`).

Every section is a frozen dataclass below. A field declares its allowed range or
choices through :func:`spec`; the loader walks the dataclasses, so adding a key to
the format is adding one field here. Every error names the key path, the value and
what is allowed; unknown keys are errors with the nearest valid key suggested.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import re
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal


class CaseError(ValueError):
    """A case file is invalid. The message names the key path and the allowed values."""


def spec(default: Any = dataclasses.MISSING, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, min_items: int = 0, doc: str = "") -> Any:
    """A dataclass field with an allowed range [lo, hi] (``lo_open``: lo excluded)."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "min_items": min_items, "doc": doc}
    if isinstance(default, dict):  # a fresh copy per instance (options tables)
        value = dict(default)
        return field(default_factory=lambda: dict(value), metadata=meta)
    if isinstance(default, list) or (dataclasses.is_dataclass(default) and not isinstance(default, type)):
        value = default
        return field(default_factory=lambda: value, metadata=meta)
    if isinstance(default, type) and dataclasses.is_dataclass(default):
        return field(default_factory=default, metadata=meta)
    return field(default=default, metadata=meta)


# --------------------------------------------------------------------------- sections
section = dataclass(frozen=True, kw_only=True)


# a case name is the output folder's name under out/ (tsto_mdo.cli): one path component,
# never "..", a path or an empty string
CASE_NAME = re.compile(r"\w[\w.+-]{0,99}")
CASE_NAME_ALLOWED = ("1 to 100 letters, digits, '_', '-', '+' or '.', starting with a letter, digit "
                     "or '_' (it names the output folder out/<name>/)")


@section
class CaseInfo:
    name: str = spec(doc="the case's name, and its output folder `out/<name>/`")
    description: str = spec("", doc="free text about the case (shown in the validation report)")

    def __post_init__(self):
        if not CASE_NAME.fullmatch(self.name):
            raise CaseError(f"case.name = {self.name!r}: allowed: {CASE_NAME_ALLOWED}")


@section
class LaunchSite:
    name: str = spec("unnamed site", doc="the site's name, by which a DOE factor names it")
    latitude_deg: float = spec(44.0, lo=-90.0, hi=90.0,
                               doc="latitude of the runway (launch azimuth, Eq. 3.22; Earth rotation)")
    elevation_m: float = spec(0.0, lo=-500.0, hi=5000.0, doc="runway elevation above sea level")


@section
class Mission:
    orbit_altitude_km: float = spec(600.0, lo=150.0, hi=2000.0, doc="target circular orbit altitude")
    orbit_inclination_deg: float | Literal["sso"] = spec("sso", lo=0.0, hi=180.0,
                                                         doc='"sso" = sun-synchronous inclination from J2 (Eq. '
                                                             '3.20-3.21), or a number in degrees')
    payload_mass_kg: float = spec(250.0, lo=0.0, hi=1.0e5, doc="payload carried to orbit")
    launch_site: LaunchSite = spec(LaunchSite)
    launch_heading: Literal["north", "south"] = spec("north",
                                                     doc='which solution of Eq. 3.23 the launch takes: "north" '
                                                         '(azimuth in [-90, 90] deg) or "south"')


@section
class Engine:
    fuel: Literal["RP-1"] = spec("RP-1", doc="fuel of the stage's engines")
    oxidizer: Literal["H2O2", "LOX"] = spec("H2O2", doc="oxidizer: hydrogen peroxide (with water) or liquid oxygen")
    oxidizer_concentration: float = spec(0.90, lo=0.70, hi=1.0,
                                         doc="mass fraction of H2O2 in the peroxide/water oxidizer (ignored for LOX)")
    mixture_ratio: float = spec(7.0, lo=0.5, hi=15.0, lo_open=True, doc="oxidizer / fuel mass ratio (O/F)")
    chamber_pressure_MPa: float = spec(10.0, lo=0.3, hi=40.0, doc="combustion chamber pressure p_c")
    mass_flow_kg_s: float = spec(10.0, lo=0.0, hi=2000.0, lo_open=True, doc="per engine")
    exit_diameter_m: float = spec(0.5, lo=0.0, hi=5.0, lo_open=True, doc="per engine")
    count: int = spec(1, lo=1, hi=50, doc="number of identical engines of the stage")
    thrust_quality_factor: float = spec(0.93, lo=0.5, hi=1.0, doc="zeta_F on thrust and Isp, Eq. 2.8")


@section
class Tanks:
    """Propellant tank pressurisation (Eq. 2.22-2.24)."""
    tank_pressure_MPa: float = spec(0.3, lo=0.05, hi=5.0, doc="propellant tank pressure, Eq. 2.22")
    pressurant_gas: Literal["helium", "nitrogen"] = spec("helium", doc="pressurant gas, Eq. 2.22-2.24")
    pressurant_temperature_K: float = spec(300.0, lo=20.0, hi=500.0,
                                           doc="pressurant storage temperature, Eq. 2.22-2.23")
    pressurant_pressure_MPa: float = spec(20.0, lo=1.0, hi=70.0, doc="pressurant storage pressure, Eq. 2.22-2.23")
    fuel_density_kg_m3: float = spec(0.0, lo=0.0, hi=2000.0,
                                     doc="fuel density; overrides the built-in propellant table when > 0")
    oxidizer_density_kg_m3: float = spec(0.0, lo=0.0, hi=2000.0,
                                         doc="oxidizer density; overrides the built-in propellant table when > 0")


@section
class Fuselage:
    diameter_m: float = spec(2.4, lo=0.3, hi=10.0, doc="fuselage (and, in series, tank) diameter")
    layout: Literal["series", "parallel"] = spec("series",
                                                 doc='where the upper stage sits: "series" (behind the first-stage '
                                                     'tanks) or "parallel" (beside them, Fig. 2.5)')
    nose_length_to_diameter: float = spec(1.4, lo=0.5, hi=5.0,
                                          doc="tangent-ogive nose length / fuselage diameter, Eq. 2.16")
    wing_position_reference: Literal["root_trailing_edge", "mac_quarter_chord"] = spec(
        "root_trailing_edge",
        doc='the wing point wing_position_to_base_m places: "root_trailing_edge" (of the theoretical root) or '
            '"mac_quarter_chord" (keeps the aerodynamic centre when the planform changes)')
    wing_position_to_base_m: float = spec(0.0, lo=-20.0, hi=50.0,
                                          doc="wing point (wing_position_reference) ahead of the fuselage base; sets "
                                              "the tail arm l_v of Eq. 2.31 (0 = flush)")
    length_m: float = spec(0.0, lo=0.0, hi=200.0,
                           doc="an existing airframe's fuselage length; 0 = derived from the packaging (Eq. 2.15)")
    base_diameter_m: float = spec(0.0, lo=0.0, hi=10.0,
                                  doc="boat-tail: area-equivalent diameter of the flat base it tapers to; 0 = a flat "
                                      "base of the whole section")
    boattail_length_m: float = spec(0.0, lo=0.0, hi=50.0,
                                    doc="boat-tail length the section tapers over to base_diameter_m (0 = none)")
    nose_radius_m: float = spec(0.0, lo=0.0, hi=5.0,
                                doc="nose-cap radius of a blunted nose (its stagnation drag); 0 = the sharp tangent "
                                    "ogive of Eq. 2.16; at most the fuselage radius")

    def __post_init__(self):
        if self.base_diameter_m > 0.0 and self.boattail_length_m <= 0.0:
            raise CaseError(f"first_stage.fuselage.base_diameter_m = {self.base_diameter_m} needs "
                            "first_stage.fuselage.boattail_length_m > 0 (the length it tapers over)")
        if self.boattail_length_m > 0.0 and self.base_diameter_m <= 0.0:
            raise CaseError(f"first_stage.fuselage.boattail_length_m = {self.boattail_length_m} needs "
                            "first_stage.fuselage.base_diameter_m > 0 (the diameter it tapers to)")
        if self.nose_radius_m > 0.5 * self.diameter_m:
            raise CaseError(f"first_stage.fuselage.nose_radius_m = {self.nose_radius_m}: allowed range "
                            f"[0, first_stage.fuselage.diameter_m / 2 = {0.5 * self.diameter_m}]")
        if self.base_diameter_m > self.diameter_m:
            raise CaseError(f"first_stage.fuselage.base_diameter_m = {self.base_diameter_m}: allowed range "
                            f"(0, first_stage.fuselage.diameter_m = {self.diameter_m}]")


@section
class WingPanel:
    """One spanwise wing panel; ``span_m`` counts both (mirrored) halves."""
    root_chord_m: float = spec(lo=0.0, hi=50.0, lo_open=True, doc="panel's inboard (theoretical) chord")
    tip_chord_m: float = spec(lo=0.0, hi=50.0, doc="panel's outboard chord (taper ratio at most 1)")
    span_m: float = spec(lo=0.0, hi=100.0, lo_open=True, doc="panel span, both mirrored halves")
    le_sweep_deg: float = spec(lo=-10.0, hi=85.0, doc="leading-edge sweep")
    thickness_to_chord: float = spec(0.08, lo=0.01, hi=0.3,
                                     doc="section thickness / chord (wing mass Eq. 2.29, friction form factor, wave "
                                         "drag)")
    le_radius_to_chord: float = spec(0.01, lo=0.0, hi=0.1, lo_open=True,
                                     doc="leading-edge radius / chord (its stagnation drag)")
    max_thickness_location: float = spec(0.4, lo=0.1, hi=0.7,
                                         doc="chordwise position of the maximum thickness / chord (form factor)")


@section
class Wing:
    panels: tuple[WingPanel, ...] = spec(min_items=1)


@section
class VerticalTail:
    root_chord_m: float = spec(2.5, lo=0.0, hi=30.0, lo_open=True, doc="fin root chord")
    tip_chord_m: float = spec(1.0, lo=0.0, hi=30.0, doc="fin tip chord")
    span_m: float = spec(2.2, lo=0.0, hi=30.0, lo_open=True, doc="fin height")
    le_sweep_deg: float = spec(45.0, lo=0.0, hi=80.0, doc="fin leading-edge sweep")
    thickness_to_chord: float = spec(0.06, lo=0.01, hi=0.3, doc="fin section thickness / chord")
    rudder_to_tail_area: float = spec(0.25, lo=0.0, hi=1.0, doc="S_r / S_v, Eq. 2.31")
    root_te_to_base_m: float = spec(0.0, lo=-20.0, hi=50.0,
                                    doc="tail root trailing edge ahead of the fuselage base (places the tail for "
                                        "l_v, Eq. 2.31); negative: the fin overhangs the base")
    count: int = spec(1, lo=1, hi=2,
                      doc="identical fins of this planform: 1 on the centreline, 2 = twin fins at +/- "
                          "lateral_position_m")
    cant_deg: float = spec(0.0, lo=-90.0, hi=90.0, doc="fin cant from the vertical (twin fins only)")
    section: Literal["naca", "diamond", "wedge"] = spec("naca",
                                                        doc="fin section shape (friction form factor, wave drag)")
    base_thickness_to_chord: float = spec(0.0, lo=0.0, hi=0.3,
                                          doc="blunt trailing-edge base thickness / chord (its base drag)")
    lateral_position_m: float = spec(0.0, lo=0.0, hi=50.0, doc="spanwise offset of twin fins from the centreline")

    def __post_init__(self):
        _single_fin_on_centreline("first_stage.vertical_tail", self.count, self.cant_deg,
                                  self.lateral_position_m)


def _single_fin_on_centreline(where: str, count: int, cant_deg: float, lateral_m: float) -> None:
    """A single fin (count 1) stands on the centreline, uncanted: the aerodynamic lattice is
    symmetric (tsto_mdo.aero.avl.validate_geometry), so the aerodynamics holds it there and its
    cant and lateral position are not free; count = 2 gives a mirrored pair."""
    for key, value in (("cant_deg", cant_deg), ("lateral_position_m", lateral_m)):
        if count == 1 and value != 0.0:
            raise CaseError(f"{where}.{key} = {value}: a single fin (count = 1) stands on the "
                            "centreline, uncanted (allowed 0); count = 2 gives a mirrored pair")


@section
class Surface:
    """A horizontal tail, canard or further fin (exposed planform, physics.shapes.LiftingSurface):
    ``span_m`` is a horizontal surface's tip-to-tip span or a fin's height; the root trailing
    edge sits ``root_te_to_base_m`` ahead of the fuselage base (negative: aft of it)."""
    role: Literal["horizontal_tail", "canard", "vertical_fin"] = spec(doc="what the surface is")
    root_chord_m: float = spec(lo=0.0, hi=50.0, lo_open=True, doc="exposed root chord")
    tip_chord_m: float = spec(lo=0.0, hi=50.0, doc="tip chord")
    span_m: float = spec(lo=0.0, hi=100.0, lo_open=True,
                         doc="a horizontal surface's tip-to-tip span, or a fin's height")
    le_sweep_deg: float = spec(lo=-10.0, hi=85.0, doc="leading-edge sweep")
    thickness_to_chord: float = spec(0.06, lo=0.01, hi=0.3, doc="section thickness / chord")
    max_thickness_location: float = spec(0.4, lo=0.1, hi=0.7,
                                         doc="chordwise position of the maximum thickness / chord (form factor)")
    section: Literal["naca", "diamond", "wedge"] = spec("naca", doc="section shape (friction form factor, wave drag)")
    base_thickness_to_chord: float = spec(0.0, lo=0.0, hi=0.3,
                                          doc="blunt trailing-edge base thickness / chord (its base drag)")
    count: int = spec(1, lo=1, hi=2, doc="a fin: one or a mirrored pair (as the vertical tail); other roles 1")
    cant_deg: float = spec(0.0, lo=-90.0, hi=90.0, doc="cant from the vertical (a pair of fins only)")
    root_te_to_base_m: float = spec(0.0, lo=-20.0, hi=100.0,
                                    doc="root trailing edge ahead of the fuselage base (negative: aft of it)")
    lateral_position_m: float = spec(0.0, lo=0.0, hi=50.0, doc="spanwise offset of a pair of fins from the centreline")

    def __post_init__(self):
        if self.role != "vertical_fin" and self.count != 1:
            raise CaseError(f"first_stage.surfaces: a {self.role} is one mirrored pair; count = "
                            f"{self.count}: allowed 1")
        if self.role == "vertical_fin":
            _single_fin_on_centreline("first_stage.surfaces", self.count, self.cant_deg,
                                      self.lateral_position_m)


@section
class FairingSpec:
    """A pod, fairing, canopy or body flap housing on the fuselage (physics.shapes.Fairing)."""
    name: str = spec("fairing", doc="the fairing's name in its drag rows and placement errors")
    count: int = spec(1, lo=1, hi=8, doc="identical fairings of this shape")
    length_m: float = spec(lo=0.0, hi=100.0, lo_open=True, doc="length, each")
    wetted_area_m2: float = spec(lo=0.0, hi=5000.0, lo_open=True, doc="each")
    frontal_area_m2: float = spec(0.0, lo=0.0, hi=500.0, doc="maximum cross-section, each")
    base_area_m2: float = spec(0.0, lo=0.0, hi=500.0, doc="flat aft base, each")
    aft_end_to_base_m: float = spec(0.0, lo=-20.0, hi=100.0,
                                    doc="aft end ahead of the fuselage base (negative: aft of it)")


@section
class Reference:
    """Reference values of the aerodynamic coefficients; 0 = the wing's (planform area, span, MAC)."""
    area_m2: float = spec(0.0, lo=0.0, hi=5000.0,
                          doc="reference area of the coefficients; 0 = the wing's planform area")
    span_m: float = spec(0.0, lo=0.0, hi=200.0, doc="reference span; 0 = the wing span")
    chord_m: float = spec(0.0, lo=0.0, hi=100.0, doc="reference chord; 0 = the wing's MAC")


@section
class Structure:
    ultimate_load_factor: float = spec(7.5, lo=1.0, hi=20.0, doc="n_ult of the wing and tail masses (Eq. 2.29, 2.31)")
    dive_dynamic_pressure_kPa: float = spec(50.0, lo=1.0, hi=500.0,
                                            doc="dive dynamic pressure q_L of the fuselage mass, Eq. 2.30")
    max_mach_sea_level: float = spec(1.0, lo=0.1, hi=5.0,
                                     doc="maximum Mach number at sea level of the tail relation (Eq. 2.31, M_H)")


@section
class FirstStage:
    propellant_mass_kg: float = spec(30000.0, lo=0.0, hi=1.0e7, lo_open=True, doc="first-stage propellant loaded")
    engine: Engine = spec(Engine)
    tanks: Tanks = spec(Tanks)
    fuselage: Fuselage = spec(Fuselage)
    wing: Wing = spec()
    vertical_tail: VerticalTail = spec(VerticalTail)
    # further lifting surfaces (horizontal tails, canards, fins) and fairings or pods
    surfaces: tuple[Surface, ...] = spec(())
    fairings: tuple[FairingSpec, ...] = spec(())
    reference: Reference = spec(Reference)
    structure: Structure = spec(Structure)

    def __post_init__(self):
        span = sum(p.span_m for p in self.wing.panels)
        if span <= self.fuselage.diameter_m:
            raise CaseError(f"first_stage.wing.panels: span_m = {span:g} m in all leaves no exposed wing "
                            f"outside the {self.fuselage.diameter_m:g} m fuselage "
                            f"(first_stage.fuselage.diameter_m); allowed: a span above {self.fuselage.diameter_m:g} m")
        if self.fuselage.length_m > 0.0:  # an airframe's own length: known now, else a model output
            problem = placement_problem(self, self.fuselage.length_m)  # the wing: by the model (planform)
            if problem:
                raise CaseError(problem)


@section
class SteeringStep:
    aoa_deg: float = spec(lo=-45.0, hi=45.0, doc="angle of attack held during the step")
    duration_s: float = spec(lo=0.0, hi=3000.0,
                             doc="step duration (an upper bound when end_flight_path_angle_deg is set)")
    end_flight_path_angle_deg: float | Literal["none"] = spec(
        "none", lo=-90.0, hi=90.0,
        doc='the step also ends when the inertial in-plane flight-path angle crosses this ("none" = it lasts its '
            'duration)')


@section
class UpperStage:
    propellant_mass_kg: float = spec(6000.0, lo=0.0, hi=1.0e6, lo_open=True,
                                     doc="upper-stage propellant loaded (solver.size_to_orbit: the initial guess)")
    engine: Engine = spec(Engine)
    tanks: Tanks = spec(Tanks)
    payload_length_m: float = spec(0.97, lo=0.0, hi=20.0, doc="ESPA payload box length (section 2.2): 38 in")
    diameter_m: float = spec(0.0, lo=0.0, hi=10.0,
                             doc="diameter the upper-stage tanks are sized with (Eq. 2.12-2.13); 0 = the fuselage "
                                 "diameter (series layout); the parallel layout needs a value")
    steering: tuple[SteeringStep, ...] = spec(())
    # the top of the atmosphere: below it the planar drag-free upper-stage model stops being
    # valid; a coast below it is flown on (orbit not reached), a smooth margin for optimizers
    coast_floor_altitude_km: float = spec(80.0, lo=0.0, hi=1000.0,
                                          doc="lowest altitude the coast to apogee may reach (top of the "
                                              "atmosphere); below it: a negative upper_stage.coast_floor_margin_km")
    # "optimal" (tsto_mdo/trajectory/upper_stage_guidance.py) keeps the coast above
    # coast_floor_altitude_km; "dymos" is slow and needs dymos. Neither flies `steering` steps:
    # steps inherited through `extends` are dropped, steps set beside the guidance are refused.
    guidance: Literal["steps", "optimal", "dymos"] = spec("steps",
                                                          doc='burn-1 steering: "steps" (the `steering` steps, the '
                                                              'thesis profile), "optimal" (linear-tangent law, least '
                                                              'propellant) or "dymos" (optimal-control reference)')


# First-stage trajectory settings (thesis 3.1, 5.3, 5.4). The sub-tables are defined
# before Trajectory because its defaults need the classes.
@section
class Takeoff:
    """Segment 1: ground run and rotation/climb to the screen height (3.1.1)."""
    max_aoa_landing_gear_deg: float = spec(25.0, lo=5.0, hi=40.0, doc="alpha_max,LG, Eq. 3.6")
    rolling_friction: float = spec(0.02, lo=0.0, hi=0.1, doc="tyre rolling coefficient (dry concrete)")
    screen_height_ft: float = spec(50.0, lo=0.0, hi=500.0, doc="end of the take-off (3.1.1)")


@section
class Ascent:
    """Segment 2: the powered pull-up to the staging flight-path angle (3.1.2).

    The thesis flies alpha of maximum L/D from the screen height (both keys 0). Their free
    values make the ascent optimisable (thesis 6.2, "First stage trajectory design"): a
    climb at the take-off flight-path angle for ``pullup_delay_s`` before the pull-up starts
    (the vehicle gains speed first), counted from the moment the thesis law itself leaves its
    gamma-hold floor (about 11.5 s after the screen height on the baseline: counted from the
    screen height, the first ~12 s of delay changed nothing, a flat response an optimizer
    cannot use), and an angle of attack ``pullup_extra_aoa_deg`` above alpha of max L/D during
    it (a faster pull-up). Both leave the law continuous at 0 and act from 0. The response to
    the extra alpha has a kink at 0 (one-sided slopes differ by ~1.6x): alpha of max L/D is a
    node of the table's alpha grid, where the piecewise-linear C_D(alpha) changes slope; no
    parametrisation that keeps the thesis law at its default removes it (a finer
    ``aero.alpha_step_deg`` shrinks it).
    """
    pullup_delay_s: float = spec(0.0, lo=0.0, hi=120.0,
                                 doc="climb at the take-off flight-path angle before the pull-up (0 = the thesis's "
                                     "law)")
    pullup_extra_aoa_deg: float = spec(0.0, lo=-10.0, hi=20.0,
                                       doc="angle of attack above alpha of max L/D during the pull-up (0 = the "
                                           "thesis's law)")


@section
class Reentry:
    """Segment 4: three re-entry phases (3.1.4, Fig. 3.4)."""
    entry_altitude_km: float = spec(86.0, lo=60.0, hi=150.0, doc="end of the coast (3.1.3)")
    max_aoa_deg: float = spec(40.0, lo=5.0, hi=60.0, doc="phase 1 alpha_max (stall / [22])")
    reference_heat_flux_kW_m2: float = spec(90.0, lo=1.0, hi=2000.0, lo_open=True,
                                            doc="phase 2 heat flux tracked, Eq. 3.7 ([7])")
    heat_flux_gain_per_s: float = spec(0.2, lo=0.0, hi=10.0,
                                       doc="heat-flux tracking feedback gain on ln(q/q_ref); removes integration "
                                           "drift")
    pullout_mach: float = spec(2.5, lo=0.3, hi=10.0, doc="phase 3 ends at this Mach")
    heat_flux_n1: float = spec(0.5, lo=0.0, hi=2.0, doc="Eq. 3.7 density exponent")
    heat_flux_n2: float = spec(3.0, lo=1.0, hi=5.0, doc="Eq. 3.7 velocity exponent")
    wall_temperature_ratio: float = spec(0.0, lo=0.0, hi=0.99, doc="g_w, Eq. 3.8")
    max_load_factor: float = spec(0.0, lo=0.0, hi=50.0,
                                  doc="load-limited return: alpha lowered from re-entry to the end of the glide "
                                      "wherever n = (L cos a + D sin a)/(m g0) would exceed this (0 = off, the "
                                      "thesis's guidance)")
    # the dive: the re-entry phases and the turn down to its bottom. A margin, not a failure,
    # for optimizers and sweeps: a dive through the runway altitude is flown on through a
    # virtual terrain, so the margin goes negative instead of the analysis failing
    floor_altitude_km: float = spec(0.0, lo=0.0, hi=60.0,
                                    doc="floor of the re-entry dive above the runway: return.reentry_floor_margin_km "
                                        "= lowest dive altitude minus this")


@section
class Turn:
    """Segment 5: unpowered turn back to the runway (3.1.5, Eq. 3.9-3.11)."""
    aoa_deg: float = spec(25.0, lo=0.0, hi=45.0, doc="angle of attack of the turn")
    bank_deg: float = spec(45.0, lo=5.0, hi=85.0, doc="bank angle of the turn")
    heading_change_deg: float = spec(180.0, lo=90.0, hi=180.0, doc="heading change at which the turn ends")


@section
class Glideback:
    """Segment 6: glide at alpha of max L/D to the screen height (3.1.6)."""
    screen_height_ft: float = spec(50.0, lo=0.0, hi=500.0, doc="end of the glide, start of the flare")


@section
class Landing:
    """Segment 7: flare at constant alpha to gamma = 0, braking run (3.1.7, Eq. 3.12-3.13)."""
    flare_aoa_deg: float = spec(15.0, lo=0.0, hi=40.0, doc="constant angle of attack of the flare")
    max_friction: float = spec(0.8, lo=0.1, hi=1.2, doc="mu_max, dry runway 0.7-0.9 [28]")
    braking_fraction: float = spec(0.9, lo=0.1, hi=1.0, doc="mu_b / mu_max, Ruijgrok [27]")


@section
class Boostback:
    """Section 5.4: a reserve of first-stage propellant burnt at the start of the glide."""
    reserve_fraction: float = spec(0.0, lo=0.0, hi=0.3,
                                   doc="share of the first-stage propellant kept for a burn at the start of the "
                                       "glide")


@section
class ReverseTakeoff:
    """Section 5.3: climb in the negative downrange direction, then pitch over the top."""
    enabled: bool = spec(False, doc="fly the reverse take-off of section 5.3")
    initial_flight_path_angle_deg: float = spec(35.0, lo=5.0, hi=85.0,
                                                doc="flight-path angle of the climb before the pitch-over")
    pitch_over_altitude_km: float = spec(16.0, lo=1.0, hi=60.0, doc="altitude where the pitch-over starts")
    pitch_over_aoa_deg: float = spec(25.0, lo=1.0, hi=45.0, doc="constant alpha of the pitch-over")


@section
class AirLaunch:
    """Validation case of section 3.3: release from a carrier aircraft, no take-off or turn."""
    enabled: bool = spec(False, doc="fly the air-launch validation case of section 3.3")
    altitude_km: float = spec(11.0, lo=0.0, hi=30.0, doc="release altitude")
    velocity_m_s: float = spec(250.0, lo=50.0, hi=1000.0, doc="release speed")
    flight_path_angle_deg: float = spec(0.0, lo=-30.0, hi=60.0, doc="flight-path angle at release")


@section
class TimeCaps:
    """Upper bound on each segment's duration [s]; exceeding one is an AnalysisError."""
    takeoff_s: float = spec(300.0, lo=1.0, hi=1.0e4, doc="longest take-off")
    ascent_s: float = spec(1000.0, lo=1.0, hi=1.0e4, doc="longest ascent")
    coast_s: float = spec(2000.0, lo=1.0, hi=1.0e5, doc="longest coast")
    reentry_s: float = spec(1500.0, lo=1.0, hi=1.0e5, doc="longest re-entry")
    turn_s: float = spec(1000.0, lo=1.0, hi=1.0e4, doc="longest turn")
    glideback_s: float = spec(5000.0, lo=1.0, hi=1.0e5, doc="longest glide back")
    landing_s: float = spec(600.0, lo=1.0, hi=1.0e4, doc="longest landing")


@section
class Trajectory:
    staging_flight_path_angle_deg: float = spec(79.0, lo=0.0, hi=90.0,
                                                doc="flight-path angle at which the first stage releases the upper "
                                                    "stage")
    include_curvature: bool = spec(False,
                                   doc="curvature term (V/r) cos(gamma) in Eq. 3.2 (a flat non-rotating Earth when "
                                       "false)")
    # the absolute tolerances scale with it (trajectory/first_stage.py _ATOL, set for 1e-7).
    # Chosen for finite-difference quality (benchmarks/bench_flight_side_by_side.py --fd-noise, baseline, 41
    # points over +-0.02 deg of staging angle and +-8 kg of propellant, RMS residual from a
    # quadratic): downrange at landing 0.77 / 0.11 / 0.02 m and staging speed 3.8 / 0.6 /
    # 0.13 mm/s at 1e-7 / 1e-8 / 1e-9, for 3,600 / 5,700 / 9,700 right-hand sides. At 1e-9
    # the component's forward difference (relative step 1e-4) of the staging speed against
    # the staging angle is within 1 % (30 % at 1e-7), and the compiled flight still costs
    # about a fortieth of the old SciPy one at 1e-7
    rtol: float = spec(1.0e-9, lo=1.0e-12, hi=1.0e-3,
                       doc="first-stage integrator relative tolerance (Dormand-Prince 5(4))")
    takeoff: Takeoff = spec(Takeoff)
    ascent: Ascent = spec(Ascent)
    reentry: Reentry = spec(Reentry)
    turn: Turn = spec(Turn)
    glideback: Glideback = spec(Glideback)
    landing: Landing = spec(Landing)
    boostback: Boostback = spec(Boostback)
    reverse_takeoff: ReverseTakeoff = spec(ReverseTakeoff)
    air_launch: AirLaunch = spec(AirLaunch)
    time_caps: TimeCaps = spec(TimeCaps)


@section
class Aero:
    backend: Literal["avl", "vspaero"] = spec("avl", doc="vortex-lattice code of the lift and induced drag")
    include_base_drag: bool = spec(True, doc="add the base drag of every flat base to the tables")
    reference_altitude_m: float = spec(10000.0, lo=0.0, hi=30000.0,
                                       doc="altitude of the standard atmosphere giving the subsonic flight Reynolds "
                                           "number (friction, Eq. 2.42)")
    surface_roughness_m: float = spec(6.34e-6, lo=0.0, hi=1e-3, lo_open=True,
                                      doc="equivalent sand roughness for the friction cut-off Reynolds number "
                                          "(Raymer Tab. 12.5)")
    # AVL mesh defaults from the convergence study (avl.AVLMesh)
    vlm_wing_chordwise: int = spec(8, lo=2, hi=50, doc="AVL wing panels chordwise, per half model")
    vlm_wing_spanwise: int = spec(16, lo=4, hi=100, doc="AVL wing panels spanwise, per half model")
    vlm_body_chordwise: int = spec(12, lo=2, hi=60, doc="AVL body panels chordwise")
    vlm_body_spanwise: int = spec(4, lo=2, hi=30, doc="AVL body panels spanwise")
    # VSPAERO lattice defaults from its mesh study (tsto_mdo.aero.vsp_model.VSPMesh, tsto_mdo.aero.vspaero)
    vsp_wing_spanwise: int = spec(64, lo=6, hi=100, doc="VSPAERO panels per half-wing spanwise")
    vsp_wing_chordwise: int = spec(24, lo=4, hi=50, doc="VSPAERO panels per half-wing chordwise")
    vsp_nose_chordwise: int = spec(8, lo=2, hi=50, doc="VSPAERO panels on the nose plate")
    vsp_wake_iterations: int = spec(3, lo=3, hi=50, doc="VSPAERO wake-relaxation iterations (it runs at least 3)")
    friction_source: Literal["buildup", "vspaero"] = spec("buildup",
                                                          doc='subsonic friction drag C_D,f: "buildup" (component '
                                                              'build-up) or "vspaero" (the VSPAERO viscous drag, '
                                                              'section 2.4.1; needs backend = "vspaero")')
    # Table grids (tables.py). No transonic correction: the table interpolates across M = 1.
    mach_subsonic: tuple[float, ...] = spec((0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95),
                                            lo=0.0, hi=0.99, min_items=2,
                                            doc="subsonic Mach grid of the tables (increasing, below 1)")
    mach_supersonic: tuple[float, ...] = spec((1.05, 1.1, 1.2, 1.4, 1.6, 1.8, 2.0, 2.5, 3.0, 3.5,
                                               4.0, 4.5, 5.0, 5.5, 6.0, 7.0, 8.0, 10.0, 12.0,
                                               15.0, 20.0), lo=1.0, hi=30.0, min_items=2,
                                              doc="supersonic Mach grid of the tables (increasing, from 1, reaching "
                                                  "20)")
    alpha_min_deg: float = spec(-10.0, lo=-30.0, hi=0.0, doc="lowest angle of attack of the tables")
    alpha_max_deg: float = spec(45.0, lo=10.0, hi=60.0, doc="highest angle of attack of the tables")
    alpha_step_deg: float = spec(1.0, lo=0.1, hi=5.0, lo_open=True, doc="angle-of-attack step of the tables")
    wave_drag_area: Literal["raymer", "mean", "max"] = spec("raymer",
                                                            doc='supersonic wave drag: "raymer" (Raymer Eq. '
                                                                '12.44-12.45) or thesis Eq. 2.48 with the "mean" or '
                                                                '"max" area')
    wave_drag_mach_hold: float = spec(8.0, lo=1.5, hi=11.0,
                                      doc="wave drag frozen above this Mach (Mach independence; Eq. 2.48 crosses "
                                          "zero near M 12)")
    # the default (tsto_mdo.aero.drag_buildup): Raymer (Aircraft Design, "leakage and protuberance drag")
    # gives 2-5 % of the parasite drag for jet transports and bombers; the upper end is taken for
    # a vehicle with thermal-protection joints, access panels and RCS ports. One value for every
    # vehicle (the validation suite uses it unchanged)
    excrescence_drag_fraction: float = spec(0.05, lo=0.0, hi=1.0,
                                            doc="excrescence, leakage and protuberance drag as a fraction of the "
                                                "friction and form drag")

    def __post_init__(self):
        # the other back end's keys would be validated and then ignored: refuse them
        other = {"avl": "vsp_", "vspaero": "vlm_"}[self.backend]
        for f in dataclasses.fields(self):
            if f.name.startswith(other) and getattr(self, f.name) != f.default:
                raise CaseError(f"aero.{f.name} = {getattr(self, f.name)!r} applies to the other "
                                f"vortex-lattice back end; aero.backend is {self.backend!r}")
        if self.friction_source == "vspaero" and self.backend != "vspaero":
            raise CaseError("aero.friction_source = 'vspaero' needs aero.backend = 'vspaero' "
                            "(allowed with 'avl': 'buildup')")


# Case keys a [[uncertainty.parameters]] entry may name (`tsto uq`, tsto_mdo.uq): every
# multiplier of [uncertainty] and the stages' thrust quality factors (zeta_F: thrust and Isp)
UQ_KEYS = ("uncertainty.first_stage_dry_mass", "uncertainty.upper_stage_dry_mass",
           "uncertainty.cd0_subsonic", "uncertainty.cdi_subsonic", "uncertainty.cd0_supersonic",
           "uncertainty.cdi_supersonic", "uncertainty.hypersonic_lift", "uncertainty.base_drag",
           "uncertainty.atmospheric_density", "first_stage.engine.thrust_quality_factor",
           "upper_stage.engine.thrust_quality_factor")
# distribution -> the keys of UncertainParameter it needs and the ones it may take
DISTRIBUTIONS = {"uniform": (("lower", "upper"), ()),
                 "triangular": (("lower", "mode", "upper"), ()),
                 "normal": (("mean", "std"), ("lower", "upper")),  # optional truncation
                 "lognormal": (("median", "log_std"), ("lower", "upper"))}


@section
class UncertainParameter:
    """One uncertain input of `tsto uq` (tsto_mdo.uq.distributions): a case key of UQ_KEYS and
    its distribution. uniform: lower, upper; triangular: lower, mode, upper; normal: mean, std;
    lognormal: median and log_std (the standard deviation of ln x). A normal or lognormal is
    truncated at lower / upper when given, else at the key's own allowed range."""
    name: str = spec(doc='the uncertain case key (one of UQ_KEYS), e.g. "uncertainty.cd0_subsonic"')
    distribution: Literal["uniform", "triangular", "normal", "lognormal"] = spec(doc="its probability distribution")
    lower: float | Literal["none"] = spec("none", doc="lower end (uniform, triangular) or truncation")
    upper: float | Literal["none"] = spec("none", doc="upper end (uniform, triangular) or truncation")
    mode: float | Literal["none"] = spec("none", doc="triangular: most likely value")
    mean: float | Literal["none"] = spec("none", doc="normal: mean")
    std: float | Literal["none"] = spec("none", lo=0.0, hi=10.0, lo_open=True, doc="normal: standard deviation")
    median: float | Literal["none"] = spec("none", lo=0.0, hi=10.0, lo_open=True, doc="lognormal: median")
    log_std: float | Literal["none"] = spec("none", lo=0.0, hi=5.0, lo_open=True,
                                            doc="lognormal: standard deviation of ln x")


@section
class Uncertainty:
    """Multiplicative factors of section 4.4, all 1.0 by default, each read at one place of
    the model: the dry masses (components/mass.py), the zero-lift and lift-dependent drag
    below / above M 1, the hypersonic lift (the lift where the Newtonian model enters, M 3
    to 5) and the base drag (aero/tables.py), the air density the first stage flies in
    (trajectory/first_stage.py). ``parameters``: their distributions for `tsto uq`."""
    first_stage_dry_mass: float = spec(1.0, lo=0.5, hi=2.0, doc="first-stage dry-mass factor, section 4.4.1")
    upper_stage_dry_mass: float = spec(1.0, lo=0.5, hi=2.0, doc="upper-stage dry-mass factor, section 4.4.1")
    cd0_subsonic: float = spec(1.0, lo=0.1, hi=5.0, doc="zero-lift drag factor below M 1")
    cdi_subsonic: float = spec(1.0, lo=0.1, hi=5.0, doc="lift-dependent drag factor below M 1")
    cd0_supersonic: float = spec(1.0, lo=0.1, hi=5.0, doc="zero-lift drag factor above M 1")
    cdi_supersonic: float = spec(1.0, lo=0.1, hi=5.0, doc="lift-dependent drag factor above M 1")
    hypersonic_lift: float = spec(1.0, lo=0.1, hi=5.0,
                                  doc="lift where the Newtonian model enters (weight 0 below M 3, 1 from M 5)")
    base_drag: float = spec(1.0, lo=0.0, hi=5.0, doc="every base drag (and the plume relief with it)")
    atmospheric_density: float = spec(1.0, lo=0.5, hi=2.0, doc="the air density the first stage flies in")
    parameters: tuple[UncertainParameter, ...] = spec(())
    method: Literal["monte_carlo", "sobol"] = spec("monte_carlo",
                                                   doc='`tsto uq`: "monte_carlo" (independent draws) or "sobol" (a '
                                                       'Saltelli sample, samples x (2 D + 2) runs: Sobol indices and '
                                                       'probabilities)')
    samples: int = spec(64, lo=2, hi=1000000, doc="Monte Carlo draws, or Saltelli base points")
    seed: int = spec(0, lo=0, hi=2**31 - 1, doc="random seed of the sample")
    confidence_level: float = spec(0.95, lo=0.5, hi=0.999,
                                   doc="two-sided level of the intervals (Wilson for probabilities, bootstrap for "
                                       "indices)")


@section
class MassLoop:
    """Nonlinear solver of the mass loop (take-off mass <-> dry mass, tsto_mdo.groups.vehicle)."""
    type: Literal["nlbgs", "newton"] = spec("nlbgs", doc="nonlinear solver of the mass loop")
    max_iterations: int = spec(50, lo=1, hi=1000, doc="its iteration limit")
    rtol: float = spec(1e-10, lo=1e-16, hi=1e-2, doc="relative to the take-off mass")


@section
class MissionLoop:
    """Nonlinear solver of the mission, present when size_to_orbit (Newton) or
    couple_dive_pressure (NonlinearBlockGS) closes a loop round the disciplines."""
    max_iterations: int = spec(30, lo=1, hi=500, doc="its iteration limit")
    # with Newton's absolute stop, rtol decides only above about 1e-3 kg / the first residual
    # (3e-4 on the baseline): a loose rtol (up to 0.1) is the quick-study setting
    rtol: float = spec(1e-6, lo=1e-12, hi=0.1,
                       doc="relative to the first residual (Newton also stops at 1e-3 kg of its balance)")


@section
class Limits:
    """Optional mission constraints (0 = off): enter the optimizer and the pass/fail table."""
    max_heat_flux_kW_m2: float = spec(0.0, lo=0.0, hi=1.0e4, doc="cap on return.peak_heat_flux_kW_m2 (0 = off)")
    max_dynamic_pressure_kPa: float = spec(0.0, lo=0.0, hi=1.0e3,
                                           doc="cap on return.max_dynamic_pressure_kPa (0 = off)")
    max_load_factor: float = spec(0.0, lo=0.0, hi=50.0, doc="cap on return.max_load_factor (0 = off)")
    runway_length_m: float = spec(0.0, lo=0.0, hi=2.0e4, doc="cap on return.landing_ground_run_m (0 = off)")


@section
class Solver:
    """How the mission model is closed and solved (the one solver section)."""
    size_to_orbit: bool = spec(False,
                               doc="BalanceComp drives the upper-stage propellant so the orbit is reached with 0 kg "
                                   "left")
    couple_dive_pressure: bool = spec(False,
                                      doc="couple the structural dive pressure q_L (Eq. 2.30) to the trajectory's "
                                          "max q")
    record: bool = spec(True, doc="SQLite recording of `tsto run`'s model evaluations")
    mass_loop: MassLoop = spec(MassLoop)
    mission_loop: MissionLoop = spec(MissionLoop)


@section
class DesignVariable:
    name: str = spec(doc='a case key that is a model input, e.g. "first_stage.wing.panels[0].span_m"')
    lower: float = spec(doc="lower bound")
    upper: float = spec(doc="upper bound")
    ref: float = spec(0.0, doc="scaling reference (0 = upper - lower)")


@section
class Constraint:
    name: str = spec(doc='a summary key that is a model output, e.g. "return.downrange_at_landing_km"')
    lower: float | Literal["none"] = spec("none", doc='lower bound ("none" = none)')
    upper: float | Literal["none"] = spec("none", doc='upper bound ("none" = none)')
    ref: float = spec(1.0, lo=0.0, lo_open=True, doc="scaling reference")


@section
class Optimize:
    """`tsto optimize` (tsto_mdo.drivers.optimize). The optimizer is a library and an algorithm:
    library = "scipy" (algorithm "SLSQP" | "COBYLA"), "ipopt" (cyipopt, no pyOptSparse needed) or
    "pyoptsparse" ("SLSQP" | "IPOPT" | "CONMIN" | "PSQP" | "SNOPT" ...). Whether the optimizer is
    installed, and the names in `options`, are checked when `tsto optimize` starts
    (tsto_mdo.drivers.optimizers), not when the case loads, so that a case can be run anywhere."""
    library: Literal["scipy", "ipopt", "pyoptsparse"] = spec("scipy", doc="the optimizer's library")
    algorithm: str = spec("", doc='"" = the default of the library (SLSQP; IPOPT for library = "ipopt")')
    options: dict[str, bool | int | float | str] = spec({},
                                                        doc="passed to the optimizer under its own names (e.g. "
                                                            "mu_strategy of IPOPT)")
    max_iterations: int = spec(40, lo=1, hi=1000, doc="optimizer iteration limit")
    # the constraint tolerance is scaled by each constraint's ref; the constraints are tightened
    # by it so that a converged optimum passes the summary's strict checks
    tolerance: float = spec(1e-4, lo=1e-10, hi=1e-1,
                            doc="optimality and constraint tolerance (constraints tightened by it)")
    # the one differenced block of the totals (event-driven: too small a step sees integrator
    # noise, too big one smears); every other partial is exact
    fd_step: float = spec(1e-3, lo=1e-7, hi=1e-1,
                          doc="relative finite-difference step of the aero + first-stage flight block")
    fd_form: Literal["forward", "central"] = spec("forward", doc="form of those differences")
    objective: str = spec("upper_stage.propellant_mass_fraction", doc="summary key minimised")
    objective_ref: float = spec(1.0, lo=0.0, lo_open=True, doc="its scaling reference")
    design_variables: tuple[DesignVariable, ...] = spec(())
    constraints: tuple[Constraint, ...] = spec(())


@section
class DoeFactor:
    """One factor of a DOE sweep (tsto_mdo.drivers.doe; names listed in its docstring)."""
    name: str = spec(doc='a scalar case key, a derived planform factor ("wing.area_factor"), "mission.launch_site" '
                         'or "case_file"')
    label: str = spec("", doc="CSV column / axis label (default: the name)")
    levels: int = spec(0, lo=0, hi=1000,
                       doc="full factorial: this many levels from lower to upper (0 = the explicit `values`)")
    lower: float = spec(0.0, lo=-1.0e9, hi=1.0e9, doc="lower end of the full factorial / Latin hypercube range")
    upper: float = spec(0.0, lo=-1.0e9, hi=1.0e9, doc="upper end of that range")
    values: tuple[float | str, ...] = spec((), doc="explicit levels: numbers, or names / paths")


@section
class DoeCase:
    """One case of generator = "list": a value per factor, in the order of doe.factors."""
    label: str = spec("", doc="row label in the CSV and the reports")
    values: tuple[float | str, ...] = spec(min_items=1, doc="a value per factor, in the order of doe.factors")


@section
class Doe:
    """Design of experiments (`tsto doe`, tsto_mdo.drivers.doe)."""
    generator: Literal["full_factorial", "latin_hypercube", "list"] = spec(
        "full_factorial", doc="how the points are made: full factorial, Latin hypercube or the explicit `cases`")
    factors: tuple[DoeFactor, ...] = spec(())
    samples: int = spec(10, lo=1, hi=1000000, doc="Latin hypercube sample count")
    seed: int = spec(0, lo=0, hi=2**31 - 1, doc="Latin hypercube random seed (reproducible plans)")
    cases: tuple[DoeCase, ...] = spec(())  # generator = "list": the explicit cases
    # spaceports the categorical "mission.launch_site" factor refers to by name
    sites: tuple[LaunchSite, ...] = spec(())
    outputs: tuple[str, ...] = spec((), doc="summary keys for the CSV and plots (empty = a default set)")
    each_case: Literal["evaluate", "close", "close_guided"] = spec(
        "evaluate",
        doc='"evaluate" (one run per point), "close" (closed by an optimisation) or "close_guided" (closed with the '
            'self-steering upper stage)')


@section
class CaseConfig:
    case: CaseInfo = spec()
    mission: Mission = spec(Mission)
    first_stage: FirstStage = spec()
    upper_stage: UpperStage = spec(UpperStage)
    trajectory: Trajectory = spec(Trajectory)
    aero: Aero = spec(Aero)
    uncertainty: Uncertainty = spec(Uncertainty)
    solver: Solver = spec(Solver)
    limits: Limits = spec(Limits)
    optimize: Optimize = spec(Optimize)
    doe: Doe = spec(Doe)
    source: str = field(default="", metadata={"internal": True})


# --------------------------------------------------------------------------- cross-key checks
# Rules between the keys of one section, run once the section is built (each key's own
# range is in its spec above). ``prefix`` is the section's key path.
def check_mach_grids(subsonic, supersonic, prefix: str = "aero") -> None:
    """The table's Mach grids (tsto_mdo.aero.tables): strictly increasing, subsonic below 1,
    supersonic from 1 (the transonic bridge covers M 1) and reaching Mach 20 (the upper
    stage's and re-entry's range)."""
    for key, grid in (("mach_subsonic", subsonic), ("mach_supersonic", supersonic)):
        grid = [float(m) for m in grid]
        bad = [i for i in range(1, len(grid)) if not grid[i] > grid[i - 1]]
        if bad:
            raise CaseError(f"{prefix}.{key} = {grid}: must be strictly increasing (entry [{bad[0]}] = "
                            f"{grid[bad[0]]} follows {grid[bad[0] - 1]})")
    if not float(subsonic[-1]) < 1.0:
        raise CaseError(f"{prefix}.mach_subsonic: every Mach number must be below 1, got {float(subsonic[-1])}")
    if not float(supersonic[0]) >= 1.0:
        raise CaseError(f"{prefix}.mach_supersonic: every Mach number must be 1 or above, got "
                        f"{float(supersonic[0])}")
    if float(supersonic[-1]) < 20.0:
        raise CaseError(f"{prefix}.mach_supersonic: must reach at least Mach 20, got {float(supersonic[-1])}")


def _check_aero(aero, prefix: str) -> None:
    check_mach_grids(aero.mach_subsonic, aero.mach_supersonic, prefix or "aero")


# taper ratio (tip / root chord) of a trapezoidal panel: beyond 1 the panel widens outboard
MAX_TAPER_RATIO = 1.0


def _check_taper(panel, prefix: str) -> None:
    taper = panel.tip_chord_m / panel.root_chord_m
    if taper > MAX_TAPER_RATIO:
        raise CaseError(f"{prefix}.tip_chord_m = {panel.tip_chord_m!r}: taper ratio tip / root chord "
                        f"= {taper:.3g} (root_chord_m = {panel.root_chord_m!r}) outside the allowed "
                        f"range [0, {MAX_TAPER_RATIO}]")


def uq_key_range(name: str) -> tuple[float, float]:
    """The allowed range [lo, hi] of a case key of UQ_KEYS (its field's spec)."""
    section_cls, attr = (Uncertainty, name.split(".")[1]) if name.startswith("uncertainty.") else (
        Engine, name.rsplit(".", 1)[1])
    meta = {f.name: f.metadata for f in dataclasses.fields(section_cls)}[attr]
    return float(meta["lo"]), float(meta["hi"])


def _check_uncertain_parameter(p, prefix: str) -> None:
    """A distribution's keys: the ones it needs are set, no other is; its support lies inside
    the key's allowed range (so that every sample is a valid case)."""
    if p.name not in UQ_KEYS:
        import difflib  # here, not at the top: the check stands alone
        near = difflib.get_close_matches(p.name, UQ_KEYS, n=1, cutoff=0.6)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise CaseError(f"{prefix}.name = {p.name!r}{hint}: allowed values are {', '.join(map(repr, UQ_KEYS))}")
    needed, optional = DISTRIBUTIONS[p.distribution]
    for key in ("lower", "upper", "mode", "mean", "std", "median", "log_std"):
        given = getattr(p, key) != "none"
        if key in needed and not given:
            raise CaseError(f"{prefix}.{key}: distribution {p.distribution!r} needs "
                            f"{', '.join(needed)}" + (f" (optional: {', '.join(optional)})" if optional else ""))
        if given and key not in needed and key not in optional:
            raise CaseError(f"{prefix}.{key} = {getattr(p, key)!r}: not a parameter of distribution "
                            f"{p.distribution!r}; it takes {', '.join(needed + optional)}")
    lo, hi = uq_key_range(p.name)
    low = lo if p.lower == "none" else p.lower
    high = hi if p.upper == "none" else p.upper
    for key, v in (("lower", low), ("upper", high)):
        if not lo <= v <= hi:
            raise CaseError(f"{prefix}.{key} = {v!r}: outside the allowed range [{lo}, {hi}] of {p.name}")
    if not low < high:
        raise CaseError(f"{prefix}: needs lower < upper, got lower = {low}, upper = {high}")
    centre = {"triangular": p.mode, "normal": p.mean, "lognormal": p.median}.get(p.distribution)
    if centre is not None and not low <= centre <= high:
        key = {"triangular": "mode", "normal": "mean", "lognormal": "median"}[p.distribution]
        raise CaseError(f"{prefix}.{key} = {centre!r}: outside the allowed range [lower = {low}, upper = {high}]")


def _check_uncertainty(u, prefix: str) -> None:
    names_ = [p.name for p in u.parameters]
    dup = sorted({n for n in names_ if names_.count(n) > 1})
    if dup:
        raise CaseError(f"{prefix or 'uncertainty'}.parameters: {dup[0]!r} is given twice (one distribution per key)")


_SECTION_CHECKS = {"Aero": _check_aero, "WingPanel": _check_taper, "VerticalTail": _check_taper,
                   "UncertainParameter": _check_uncertain_parameter, "Uncertainty": _check_uncertainty}


def _place(key: str, value: float, what: str, extent: float, offset: float, length: float,
           note: str) -> str | None:
    """Whether a part whose reference point sits ``value + offset`` ahead of the fuselage base,
    its forward end ``extent`` ahead of that, starts on a ``length`` fuselage: the forward end
    not ahead of the nose, and ahead of the base."""
    front = length - (value + offset) - extent  # forward end, from the nose
    if 0.0 <= front < length:
        return None
    where = (f"{-front:.3g} m ahead of the nose" if front < 0.0 else
             f"{front - length:.3g} m aft of the base (off the body)" if front > length else "at the base (off the body)")
    lo, hi = -extent - offset, length - extent - offset
    return (f"{key} = {value:g} m puts the {what} {where} of the {length:.4g} m fuselage{note}; "
            f"allowed: ({lo:.4g}, {hi:.4g}] m on this fuselage")


def placement_problem(fs: FirstStage, length: float, *, packaged: bool = False,
                      wing: tuple[float, float, float] | None = None,
                      tail_root_chord: float | None = None) -> str | None:
    """The first wing, tail, surface or fairing position of ``fs`` off a ``length`` m fuselage
    (the sentence naming the key, both numbers and the allowed range), None if all are on it.
    Each part's forward end must lie on the body: the wing's exposed root leading edge (at the
    fuselage side: a theoretical root may reach ahead of the nose inside the body), the tail's,
    each surface's root leading edge, each fairing's forward end. ``wing``: the model's
    (position, root trailing edge minus position, exposed root LE ahead of the root trailing
    edge) [m], from the planform (None: not checked); ``tail_root_chord``: the model's value."""
    vt = fs.vertical_tail
    parts = [] if wing is None else [wing_placement_part(fs.fuselage.wing_position_reference, *wing)]
    parts.append(tail_placement_part(vt.root_te_to_base_m, tail_root_chord or vt.root_chord_m))
    return misplaced_part(parts + attached_placement_parts(fs), length, packaged)


def wing_placement_part(reference: str, position: float, offset: float, extent: float) -> tuple:
    """The wing's (key, value, part, extent, offset) of :func:`misplaced_part`: its exposed root
    leading edge, placed by ``reference`` (``first_stage.fuselage.wing_position_reference``)."""
    what = "wing's exposed root leading edge" + ("" if reference == "root_trailing_edge" else
                                                 f" (placed by its {reference.replace('_', ' ')})")
    return ("first_stage.fuselage.wing_position_to_base_m", position, what, extent, offset)


def tail_placement_part(root_te_to_base: float, root_chord: float) -> tuple:
    """The vertical tail's (key, value, part, extent, offset) of :func:`misplaced_part`."""
    return ("first_stage.vertical_tail.root_te_to_base_m", root_te_to_base,
            "vertical tail root leading edge", root_chord, 0.0)


def attached_placement_parts(fs: FirstStage) -> list[tuple]:
    """The (key, value, part, extent, offset) of each further surface and fairing of ``fs``."""
    parts = []
    for i, sf in enumerate(fs.surfaces):
        parts.append((f"first_stage.surfaces[{i}].root_te_to_base_m", sf.root_te_to_base_m,
                      f"{sf.role.replace('_', ' ')} root leading edge", sf.root_chord_m, 0.0))
    for i, fr in enumerate(fs.fairings):
        parts.append((f"first_stage.fairings[{i}].aft_end_to_base_m", fr.aft_end_to_base_m,
                      f"fairing '{fr.name}' forward end", fr.length_m, 0.0))
    return parts


def misplaced_part(parts, length: float, packaged: bool = False) -> str | None:
    """The sentence of the first of ``parts`` ((key, value, part, extent, offset), see
    :func:`_place`) off a ``length`` m fuselage, None if all are on it; ``packaged``: the
    length is the packaging's (Eq. 2.15), not the case's ``first_stage.fuselage.length_m``."""
    note = (" (its length from the packaging, Eq. 2.15)" if packaged else " (first_stage.fuselage.length_m)")
    for key, value, what, extent, offset in parts:
        problem = _place(key, value, what, extent, offset, length, note)
        if problem:
            return problem
    return None


# --------------------------------------------------------------------------- loading
# Keys that existed once and were removed: key path -> where the quantity is set now. One
# name per quantity: a removed duplicate is refused with a pointer, never silently ignored.
_LOGISTIC = ("the thesis's logistic arrow-wing/Newtonian bridge (Eq. 2.63-2.66) is no longer part of "
             "the aero model: shock-expansion and modified Newtonian theory replace it (tsto_mdo.aero.lift)")
# Keys renamed: old key path -> the new one (a case giving the old key is refused, naming the new)
RENAMED_KEYS = {
    **{f"solver.{k}": f"solver.mass_loop.{k}" for k in ("type", "max_iterations", "rtol")},
    **{f"model.{k}": f"solver.{k}" for k in ("size_to_orbit", "couple_dive_pressure", "record")},
    **{f"model.{k}": f"solver.mission_loop.{k}" for k in ("max_iterations", "rtol")},
    "model": "solver",  # the [model] table is now part of [solver]
    "optimize.driver": "optimize.library",  # "driver" is OpenMDAO's word for what runs the model
}
# the old optimize.driver values that named an algorithm too -> what to write now
_OLD_DRIVERS = {"slsqp": ("scipy", "SLSQP"), "cobyla": ("scipy", "COBYLA"), "snopt": ("pyoptsparse", "SNOPT")}

REMOVED_KEYS = {
    **{f"aero.{k}": _LOGISTIC for k in ("bridge_k_newton", "bridge_k_arrow", "bridge_mach_mid_newton",
                                         "bridge_mach_mid_arrow")},
    "aero.supersonic_friction_hold": "friction is no longer held at its subsonic value above M 1: the "
                                     "compressible build-up (tsto_mdo.aero.drag_buildup) computes it at "
                                     "every Mach, and every base has its own base drag",
    "aero.wing_te_offset_m": "the wing position is set by first_stage.fuselage.wing_position_to_base_m "
                             "and wing_position_reference",
    "first_stage.fuselage.wing_root_te_to_base_m": "it is now first_stage.fuselage.wing_position_to_base_m "
                                                   "with wing_position_reference = 'root_trailing_edge' (the default)",
}


def _merge(base: dict, over: dict) -> dict:
    """Tables merge key by key; everything else (arrays of tables included) replaces."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _inherited_steps_unused(base: dict, own: dict) -> dict:
    """``base`` (the merged extended case) without its upper-stage steering steps when this
    file (``own``) chooses a guidance that flies none and sets no steps itself: the steps
    were set for the extended case, not by this file, and would only be refused. Steps this
    file sets are kept (and refused with that guidance, tsto_mdo.groups.mission)."""
    mine, theirs = own.get("upper_stage"), base.get("upper_stage")
    if (isinstance(mine, dict) and isinstance(theirs, dict) and "steering" in theirs
            and "steering" not in mine and mine.get("guidance", "steps") != "steps"):
        return {**base, "upper_stage": {k: v for k, v in theirs.items() if k != "steering"}}
    return base


def _read_raw(path: Path, chain: tuple[Path, ...] = ()) -> dict:
    path = path.resolve()
    if path in chain:
        raise CaseError(f"{path}: 'extends' cycle: " + " -> ".join(str(p) for p in chain + (path,)))
    where = f" (extended from {chain[-1]})" if chain else ""
    if path.is_dir():
        raise CaseError(f"{path}{where} is a folder, not a case file (give a .toml file)")
    if not path.is_file():
        raise CaseError(f"case file not found: {path}{where}")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CaseError(f"{path}{where}: cannot be read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark (some Windows editors) is dropped
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise CaseError(f"{path}{where}: not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line}); "
                        "TOML case files must be saved as UTF-8") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: not valid TOML: {exc}") from None
    parent = raw.pop("extends", None)
    if parent is None:
        return raw
    if not isinstance(parent, str):
        raise CaseError(f"{path}: key 'extends' must be a file name string, got {parent!r}")
    base = _read_raw(path.parent / parent, chain + (path,))
    return _merge(_inherited_steps_unused(base, raw), raw)


@functools.cache
def type_hints(cls: type) -> dict[str, Any]:
    """The resolved field types of a case dataclass, computed once per class: a sweep builds a
    case per point and ``typing.get_type_hints`` was a third of that build."""
    return typing.get_type_hints(cls)


@functools.cache
def key_paths(cls: type | None = None, prefix: str = "") -> tuple[str, ...]:
    """Every key path of the case format (tables too), an array of tables as ``name[]``."""
    cls = cls or CaseConfig
    hints = type_hints(cls)
    paths = []
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        path, typ = f"{prefix}{f.name}", hints[f.name]
        paths.append(path)
        if typing.get_origin(typ) is tuple and dataclasses.is_dataclass(typing.get_args(typ)[0]):
            paths.extend(key_paths(typing.get_args(typ)[0], f"{path}[]."))
        elif dataclasses.is_dataclass(typ):
            paths.extend(key_paths(typ, f"{path}."))
    return tuple(paths)


def edit_distance(a: str, b: str) -> int:
    """Levenshtein distance: single-character insertions, deletions and substitutions."""
    row = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        prev, row[0] = row[0], i
        for j, cb in enumerate(b, 1):
            prev, row[j] = row[j], min(row[j] + 1, row[j - 1] + 1, prev + (ca != cb))
    return row[-1]


_INDEX = re.compile(r"\[\d*\]")


def nearest(name: str, candidates) -> str | None:
    """The candidate nearest to ``name`` by edit distance over the whole string; None when
    none is near (more than a quarter of it, at least 3 characters, would change) or it is
    ``name`` itself."""
    pool = sorted(candidates)
    if not pool:
        return None
    best = min(pool, key=lambda p: (edit_distance(name, p), p))
    return None if best == name or edit_distance(name, best) > max(3, len(name) // 4) else best


def nearest_key(path: str) -> str | None:
    """The case key path nearest to ``path`` by edit distance over the whole path (a key in
    the wrong section is found too), with ``path``'s array indices; None when none is near
    (:func:`nearest`)."""
    typed = _INDEX.sub("[]", path)
    best = nearest(typed, key_paths())
    if best is None:
        return None
    indices = iter(_INDEX.findall(path))
    return re.sub(r"\[\]", lambda m: next(indices, "[0]"), best)


def _describe(meta: dict) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") else "["
    return f"{left}{lo}, {hi}]"


def _check_number(path: str, value: Any, typ: type, meta: dict) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{path} = {value!r}: expected a {typ.__name__}")
    if typ is int and not float(value).is_integer():
        raise CaseError(f"{path} = {value!r}: expected an integer")
    if not math.isfinite(value):
        raise CaseError(f"{path} = {value!r}: must be finite")
    lo, hi = meta.get("lo"), meta.get("hi")
    bad = (lo is not None and (value < lo or (meta.get("lo_open") and value == lo))) or (
        hi is not None and value > hi)
    if bad:
        raise CaseError(f"{path} = {value!r}: outside the allowed range {_describe(meta)}")
    return typ(value)


def _convert(path: str, value: Any, typ: Any, meta: dict) -> Any:
    origin = typing.get_origin(typ)
    if dataclasses.is_dataclass(typ):
        if not isinstance(value, dict):
            raise CaseError(f"{path} = {value!r}: expected a table")
        return _build(typ, value, path)
    if origin is tuple:
        (item_type, _ellipsis) = typing.get_args(typ)
        if not isinstance(value, list):
            raise CaseError(f"{path} = {value!r}: expected an array")
        if len(value) < meta.get("min_items", 0):
            raise CaseError(f"{path}: needs at least {meta['min_items']} entries, got {len(value)}")
        return tuple(_convert(f"{path}[{i}]", v, item_type, meta) for i, v in enumerate(value))
    if origin is dict:  # a table of scalars passed through (checked by whoever reads it)
        if not isinstance(value, dict):
            raise CaseError(f"{path} = {value!r}: expected a table")
        for key, item in value.items():
            if not isinstance(item, (bool, int, float, str)) or (isinstance(item, float) and not math.isfinite(item)):
                raise CaseError(f"{path}.{key} = {item!r}: expected a finite number, a string or true/false")
        return dict(value)  # TOML's own types kept: IPOPT tells integer from real options
    if origin is Literal:
        choices = typing.get_args(typ)
        if value not in choices:
            raise CaseError(f"{path} = {value!r}: allowed values are {', '.join(map(repr, choices))}")
        return value
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(typ):
            try:
                return _convert(path, value, option, meta)
            except CaseError as exc:
                errors.append(str(exc).split(": ", 1)[-1])
        raise CaseError(f"{path} = {value!r}: " + "; or ".join(errors))
    if typ is bool:
        if not isinstance(value, bool):
            raise CaseError(f"{path} = {value!r}: expected true or false")
        return value
    if typ in (float, int):
        return _check_number(path, value, typ, meta)
    if typ is str:
        if not isinstance(value, str):
            raise CaseError(f"{path} = {value!r}: expected a string")
        return value
    raise TypeError(f"unsupported case field type {typ!r} at {path}")  # programming error


def _refuse_renamed(path: str, value: Any) -> None:
    """A CaseError naming the new key if ``path`` (or, for a renamed table, its first key) was renamed."""
    if isinstance(value, dict) and value and path in RENAMED_KEYS:
        first = f"{path}.{next(iter(value))}"
        if first in RENAMED_KEYS:
            path = first
    if path in RENAMED_KEYS:
        note = ""
        if path == "optimize.driver" and value in _OLD_DRIVERS:
            note = ' with library = "{}", algorithm = "{}"'.format(*_OLD_DRIVERS[value])
        raise CaseError(f"key '{path}' was renamed: it is now '{RENAMED_KEYS[path]}'{note}")


def _build(cls: type, raw: dict, prefix: str = "") -> Any:
    hints = type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    for key in raw:
        if key not in fields:
            path = f"{prefix}.{key}" if prefix else key
            if path in REMOVED_KEYS:
                raise CaseError(f"key '{path}' was removed: {REMOVED_KEYS[path]}")
            _refuse_renamed(path, raw[key])
            near = nearest_key(path)
            hint = f"; did you mean '{near}'?" if near else f"; valid keys: {', '.join(fields)}"
            raise CaseError(f"unknown key '{path}'{hint}")
    kwargs = {}
    for name, f in fields.items():
        path = f"{prefix}.{name}" if prefix else name
        if name in raw:
            kwargs[name] = _convert(path, raw[name], hints[name], dict(f.metadata))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise CaseError(f"missing required key '{path}'")
        elif dataclasses.is_dataclass(hints[name]) and f.default_factory is not dataclasses.MISSING:
            kwargs[name] = _build(hints[name], {}, path)  # defaults still validated
    obj = cls(**kwargs)
    check = _SECTION_CHECKS.get(cls.__name__)
    if check is not None:
        check(obj, prefix)
    return obj


def load_case(source: str | Path | dict) -> CaseConfig:
    """Load, merge (``extends``) and validate a case file, or validate a raw dict."""
    if isinstance(source, dict):
        raw, where = dict(source), ""
        raw.pop("extends", None)
    else:
        where = str(Path(source).resolve())
        raw = _read_raw(Path(source))
    try:
        config = _build(CaseConfig, raw)
    except CaseError as exc:
        raise CaseError(f"{where}: {exc}" if where else str(exc)) from None
    return dataclasses.replace(config, source=where)


def to_dict(obj: Any) -> Any:
    """Config -> plain dict/list (e.g. for writing back or recording)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.metadata.get("internal")}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def with_overrides(config: CaseConfig, overrides: dict[str, Any]) -> CaseConfig:
    """A new validated config with dotted-path overrides, e.g. ``{"first_stage.wing.panels[0].span_m": 12}``."""
    raw = to_dict(config)
    for dotted, value in overrides.items():
        node: Any = raw
        parts = dotted.replace("]", "").replace("[", ".").split(".")
        for k, part in enumerate(parts):
            if isinstance(node, list):
                if not (part.isdigit() and int(part) < len(node)):
                    where = ".".join(parts[:k]) or dotted
                    raise CaseError(f"{dotted}: index [{part}] out of range, the case has "
                                    f"{len(node)} entries in {where}")
                part = int(part)
            if k == len(parts) - 1:
                node[part] = list(value) if isinstance(value, tuple) else value  # TOML arrays
            else:
                node = node[part] if isinstance(node, list) else node.setdefault(part, {})
    new = _build(CaseConfig, raw)
    return dataclasses.replace(new, source=config.source)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def dump_case(config: CaseConfig, header: str = "") -> str:
    """A complete, loadable TOML case file of ``config`` (e.g. an optimum to re-run)."""
    lines = [f"# {line}" for line in header.splitlines()]

    def table(path: str, data: dict, array: bool = False):
        scalars = {k: v for k, v in data.items() if not isinstance(v, dict)
                   and not (isinstance(v, list) and v and isinstance(v[0], dict))}
        lines.append("")
        lines.append(f"[[{path}]]" if array else f"[{path}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in scalars.items())
        for k, v in data.items():
            if isinstance(v, dict):
                table(f"{path}.{k}", v)
            elif isinstance(v, list) and v and isinstance(v[0], dict):
                for item in v:
                    table(f"{path}.{k}", item, array=True)

    for key, value in to_dict(config).items():
        table(key, value)
    return "\n".join(lines).lstrip("\n") + "\n"
