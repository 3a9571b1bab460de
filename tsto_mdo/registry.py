"""The registry of quantities: one entry per case key and per summary key, as Aviary's
variable metadata holds one entry per variable.

An entry (:class:`Quantity`) gives the key path (``first_stage.wing.panels[i].span_m``,
``return.downrange_at_landing_km``; list items as ``[i]``), the promoted OpenMDAO variable
it is, its units (written out here, never parsed from the key: ``tests/test_registry.py``
checks each against the key's unit suffix), a description, the default (case keys: read
from the case dataclasses of :mod:`tsto_mdo.case`, not restated) and the thesis reference
where there is one. Component inputs (``components/case_io.py``), the summary's keys
(docs/summary_json.md, ``tests/contract.py``), the mission constraints, the DOE's columns and
the report's rows are all read from it.

The variable of a key is the key with ``:`` between object levels, item indices dropped
and the unit suffix removed (``first_stage.delta_v_m_s.gravity_loss`` ->
``first_stage:delta_v:gravity_loss`` in m/s), as OpenConcept names its data
``ac|geom|wing|S_ref``, unless the entry names another (a summary key that echoes a model
input, or a variable renamed to say what it is).
"""
from __future__ import annotations

import dataclasses
import math
import re
import typing
from dataclasses import dataclass
from typing import Any, Iterator

from .case import CaseConfig, type_hints

# OpenMDAO units -> the key suffix that spells them (docs/case_file.md, docs/summary_json.md)
SUFFIXES = {
    "kg": "_kg", "kg/s": "_kg_s", "kg/m**3": "_kg_m3", "m": "_m", "m**2": "_m2", "m**3": "_m3",
    "km": "_km", "ft": "_ft", "m/s": "_m_s", "s": "_s", "1/s": "_per_s", "deg": "_deg", "K": "_K",
    "kN": "_kN", "MPa": "_MPa", "kPa": "_kPa", "kW/m**2": "_kW_m2",
}
SHOWN_UNITS = {"m**2": "m2", "m**3": "m3", "kg/m**3": "kg/m3", "kW/m**2": "kW/m2"}  # as docs/ spell them
_INDEX = re.compile(r"\[(\d+|i)\]")


class _Required:
    """The default of a case key the file must give."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()


@dataclass(frozen=True)
class Quantity:
    """One case key or summary key."""
    key: str  # key path, list items as [i]
    units: str | None  # OpenMDAO units; None: dimensionless, or not a number
    description: str = ""  # case keys: the field's spec(doc=...) (tsto_mdo.case); docs/case_file.md shows it
    reference: str = ""  # thesis equation / table / section
    default: Any = None  # case keys: the case dataclass's default (REQUIRED if none)
    kind: str = "case"  # "case" (a case key, maybe also reported) or "summary" (reported only)
    variable_name: str | None = None  # the promoted variable when not the key's rule
    contract: bool = False  # summary key of every completed run (the C of docs/summary_json.md)
    discipline: str = ""  # summary key: the mission discipline that computes it
    flag: bool = False  # summary key: a 0/1 output reported as a boolean
    label: str = ""  # summary key: its short name in the printed report
    ref: float | None = None  # summary key: its output's scaling reference, in the key's units

    @property
    def report_label(self) -> str:
        """``label [units]`` as the printed report writes it (``[-]``: dimensionless)."""
        return f"{self.label or self.key.rsplit('.', 1)[-1]} [{SHOWN_UNITS.get(self.units, self.units or '-')}]"

    @property
    def variable(self) -> str:
        """The promoted variable name (see the module doc)."""
        if self.variable_name:
            return self.variable_name
        suffix = SUFFIXES.get(self.units, "\0")
        parts = [p[: -len(suffix)] if p.endswith(suffix) and len(p) > len(suffix) else p
                 for p in _INDEX.sub("", self.key).split(".")]
        return ":".join(parts)


# --------------------------------------------------------------------------- case keys
# Units of every case key that has them (the rest are dimensionless numbers, names or choices)
_M, _DEG, _S, _KM = "m", "deg", "s", "km"
CASE_UNITS = {
    "mission.orbit_altitude_km": _KM, "mission.orbit_inclination_deg": _DEG, "mission.payload_mass_kg": "kg",
    "mission.launch_site.latitude_deg": _DEG, "mission.launch_site.elevation_m": _M,
    **{f"{st}.{k}": u for st in ("first_stage", "upper_stage") for k, u in (
        ("propellant_mass_kg", "kg"), ("engine.chamber_pressure_MPa", "MPa"), ("engine.mass_flow_kg_s", "kg/s"),
        ("engine.exit_diameter_m", _M), ("tanks.tank_pressure_MPa", "MPa"), ("tanks.pressurant_pressure_MPa", "MPa"),
        ("tanks.pressurant_temperature_K", "K"), ("tanks.fuel_density_kg_m3", "kg/m**3"),
        ("tanks.oxidizer_density_kg_m3", "kg/m**3"))},
    **{f"first_stage.fuselage.{k}": _M for k in ("diameter_m", "wing_position_to_base_m", "length_m",
                                                  "base_diameter_m", "boattail_length_m", "nose_radius_m")},
    **{f"first_stage.wing.panels[i].{k}": u for k, u in (("root_chord_m", _M), ("tip_chord_m", _M),
                                                         ("span_m", _M), ("le_sweep_deg", _DEG))},
    **{f"first_stage.vertical_tail.{k}": u for k, u in (
        ("root_chord_m", _M), ("tip_chord_m", _M), ("span_m", _M), ("le_sweep_deg", _DEG),
        ("root_te_to_base_m", _M), ("cant_deg", _DEG), ("lateral_position_m", _M))},
    **{f"first_stage.surfaces[i].{k}": u for k, u in (
        ("root_chord_m", _M), ("tip_chord_m", _M), ("span_m", _M), ("le_sweep_deg", _DEG), ("cant_deg", _DEG),
        ("root_te_to_base_m", _M), ("lateral_position_m", _M))},
    **{f"first_stage.fairings[i].{k}": u for k, u in (
        ("length_m", _M), ("wetted_area_m2", "m**2"), ("frontal_area_m2", "m**2"), ("base_area_m2", "m**2"),
        ("aft_end_to_base_m", _M))},
    "first_stage.reference.area_m2": "m**2", "first_stage.reference.span_m": _M,
    "first_stage.reference.chord_m": _M, "first_stage.structure.dive_dynamic_pressure_kPa": "kPa",
    "upper_stage.payload_length_m": _M, "upper_stage.diameter_m": _M,
    "upper_stage.steering[i].aoa_deg": _DEG, "upper_stage.steering[i].duration_s": _S,
    "upper_stage.steering[i].end_flight_path_angle_deg": _DEG, "upper_stage.coast_floor_altitude_km": _KM,
    "trajectory.staging_flight_path_angle_deg": _DEG, "trajectory.takeoff.max_aoa_landing_gear_deg": _DEG,
    "trajectory.takeoff.screen_height_ft": "ft", "trajectory.ascent.pullup_delay_s": _S,
    "trajectory.ascent.pullup_extra_aoa_deg": _DEG, "trajectory.reentry.entry_altitude_km": _KM,
    "trajectory.reentry.max_aoa_deg": _DEG, "trajectory.reentry.reference_heat_flux_kW_m2": "kW/m**2",
    "trajectory.reentry.heat_flux_gain_per_s": "1/s", "trajectory.reentry.floor_altitude_km": _KM,
    "trajectory.turn.aoa_deg": _DEG, "trajectory.turn.bank_deg": _DEG, "trajectory.turn.heading_change_deg": _DEG,
    "trajectory.glideback.screen_height_ft": "ft", "trajectory.landing.flare_aoa_deg": _DEG,
    "trajectory.reverse_takeoff.initial_flight_path_angle_deg": _DEG,
    "trajectory.reverse_takeoff.pitch_over_altitude_km": _KM, "trajectory.reverse_takeoff.pitch_over_aoa_deg": _DEG,
    "trajectory.air_launch.altitude_km": _KM, "trajectory.air_launch.velocity_m_s": "m/s",
    "trajectory.air_launch.flight_path_angle_deg": _DEG,
    **{f"trajectory.time_caps.{k}_s": _S for k in ("takeoff", "ascent", "coast", "reentry", "turn", "glideback",
                                                    "landing")},
    "aero.reference_altitude_m": _M, "aero.surface_roughness_m": _M, "aero.alpha_min_deg": _DEG,
    "aero.alpha_max_deg": _DEG, "aero.alpha_step_deg": _DEG,
    "limits.max_heat_flux_kW_m2": "kW/m**2", "limits.max_dynamic_pressure_kPa": "kPa",
    "limits.runway_length_m": _M, "doe.sites[i].latitude_deg": _DEG, "doe.sites[i].elevation_m": _M,
}
# thesis references of case keys (the equation or table the key enters)
CASE_REFERENCES = {
    "mission.orbit_inclination_deg": "Eq. 3.20-3.21 (\"sso\")",
    "mission.launch_heading": "Eq. 3.23",
    **{f"{st}.tanks.{k}": "Eq. 2.22-2.24" for st in ("first_stage", "upper_stage")
       for k in ("tank_pressure_MPa", "pressurant_gas", "pressurant_temperature_K", "pressurant_pressure_MPa")},
    "first_stage.structure.dive_dynamic_pressure_kPa": "Eq. 2.30",
    "trajectory.reentry.reference_heat_flux_kW_m2": "Eq. 3.7",
}


# case keys whose variable is not the key's rule: the fuselage's computed length and boat-tail
# length are first_stage:fuselage:length / :boattail_length (outputs); the case's own values,
# inputs only when set, are the given ones
CASE_VARIABLES = {"first_stage.fuselage.length_m": "first_stage:fuselage:given_length",
                  "first_stage.fuselage.boattail_length_m": "first_stage:fuselage:given_boattail_length"}


def case_fields(cls: type, prefix: str = "") -> Iterator[tuple[str, dataclasses.Field, Any]]:
    """(key path, field, type hint) of every leaf key of the case schema class ``cls``."""
    hints = type_hints(cls)  # resolved once per class (tsto_mdo.case)
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        path, typ = (f"{prefix}.{f.name}" if prefix else f.name), hints[f.name]
        args = typing.get_args(typ)
        if dataclasses.is_dataclass(typ):
            yield from case_fields(typ, path)
        elif typing.get_origin(typ) is tuple and args and dataclasses.is_dataclass(args[0]):
            yield from case_fields(args[0], f"{path}[i]")
        else:
            yield path, f, typ


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else REQUIRED


def _case_entries() -> Iterator[Quantity]:
    for key, f, _typ in case_fields(CaseConfig):
        yield Quantity(key=key, units=CASE_UNITS.get(key), description=f.metadata.get("doc", ""),
                       reference=CASE_REFERENCES.get(key, ""), default=_default(f),
                       variable_name=CASE_VARIABLES.get(key))


# --------------------------------------------------------------------------- summary keys
# Table 2.1 rows of the mass breakdowns (tsto_mdo.physics.mass computes them)
FIRST_STAGE_ROWS = ("rocket_engine", "thrust_structure", "fuel_tank", "oxidizer_tank",
                    "tank_thermal_protection", "intertank_structure", "pressurant_tanks", "valves",
                    "avionics", "electrical_power_system", "payload_bay", "fuselage", "wing",
                    "vertical_tail", "landing_gear")
UPPER_STAGE_ROWS = ("rocket_engine", "thrust_structure", "fuel_tank", "oxidizer_tank",
                    "tank_thermal_protection", "intertank_structure", "pressurant_tanks", "valves",
                    "avionics", "electrical_power_system", "payload_adapter")
STAGES = ("first_stage", "upper_stage")


CASE = tuple(_case_entries())
_CASE_KEYS = {q.key: q for q in CASE}


def _summary(discipline: str, rows) -> tuple[Quantity, ...]:
    """Summary entries of one discipline from rows (key, units, contract, description[, reference[, variable]]);
    a summary key that is a case key too (``first_stage.propellant_mass_kg``) is one entry, the case key's."""
    out = []
    for key, units, contract, desc, *rest in rows:
        ref, var = (rest + ["", None])[:2]
        case = _CASE_KEYS.get(key)
        if case is not None and case.units != units:
            raise ValueError(f"{key}: summary units {units!r} differ from the case key's {case.units!r}")
        out.append(Quantity(key=key, units=None if units == "bool" else units, description=desc,
                            reference=ref or (case.reference if case else ""),
                            default=case.default if case else None, kind="case" if case else "summary",
                            variable_name=var, contract=contract, discipline=discipline, flag=units == "bool"))
    return tuple(out)


def _stage_rows(st: str) -> list[tuple]:
    first = st == "first_stage"
    return [
        (f"{st}.total_mass_kg", "kg", True, "take-off mass, upper stage and payload included" if first
         else "dry + propellant + payload", "", "vehicle:takeoff_mass" if first else None),
        (f"{st}.dry_mass_kg", "kg", True, "empty mass (Table 2.1 sum, times the uncertainty factor)", "Table 2.1"),
        (f"{st}.propellant_mass_kg", "kg", True, "propellant loaded"),
        (f"{st}.propellant_mass_fraction", None, True, "propellant / take-off mass" if first
         else "propellant / (propellant + dry + payload)"),
        (f"{st}.thrust_vac_kN", "kN", True, "all engines, vacuum (thrust quality factor applied)"),
        (f"{st}.thrust_sl_kN", "kN", first, "all engines, sea level"),
        (f"{st}.isp_vac_s", "s", True, "specific impulse, vacuum"),
        (f"{st}.isp_sl_s", "s", first, "specific impulse, sea level"),
        (f"{st}.mass_flow_kg_s", "kg/s", False, "all engines"),
        (f"{st}.engine_length_m", "m", False, "engine length", "Eq. 2.14", f"{st}:engine:length"),
    ]


_VEHICLE = _summary("vehicle", [
    *_stage_rows("first_stage"), *_stage_rows("upper_stage"),
    *((f"first_stage.mass_breakdown_kg.{r}", "kg", True, "Table 2.1 row", "Table 2.1") for r in FIRST_STAGE_ROWS),
    *((f"upper_stage.mass_breakdown_kg.{r}", "kg", True, "Table 2.1 row", "Table 2.1") for r in UPPER_STAGE_ROWS),
    ("first_stage.fuselage_length_m", "m", True, "fuselage length", "Eq. 2.15", "first_stage:fuselage:length"),
    ("first_stage.fuselage_diameter_m", "m", False, "fuselage diameter (the case's)", "",
     "first_stage:fuselage:diameter"),
    ("first_stage.fuselage_height_m", "m", False, "fuselage height", "", "first_stage:fuselage:height"),
    ("first_stage.fuselage_wetted_area_m2", "m**2", False, "fuselage wetted area", "",
     "first_stage:fuselage:wetted_area"),
    ("first_stage.fuselage_volume_m3", "m**3", False, "fuselage volume", "", "first_stage:fuselage:volume"),
    ("first_stage.fuselage_base_area_m2", "m**2", False, "the flat base (after a boat-tail, if any)", "",
     "first_stage:fuselage:base_area"),
    ("first_stage.wing_area_m2", "m**2", True, "theoretical wing area of all panels", "", "first_stage:wing:area"),
    ("first_stage.wing_span_m", "m", False, "wing span", "", "first_stage:wing:span"),
    ("first_stage.wing_aspect_ratio", None, False, "wing aspect ratio", "", "first_stage:wing:aspect_ratio"),
    ("upper_stage.payload_mass_kg", "kg", True, "mission.payload_mass_kg", "", "mission:payload_mass"),
    ("upper_stage.length_m", "m", False, "stage length"),
    ("upper_stage.diameter_m", "m", False, "tank diameter"),
])
_AERO = _summary("aero", [
    ("aero.max_lift_to_drag_subsonic", None, True, "highest L/D over the subsonic table"),
    ("aero.max_lift_to_drag_subsonic_mach", None, False, "the Mach number where it is reached"),
    ("aero.max_lift_to_drag_mach_0_3", None, True, "highest L/D at M 0.3"),
    ("aero.alpha_max_lift_to_drag_mach_0_3_deg", "deg", False, "its angle of attack"),
    ("aero.reference_area_m2", "m**2", False, "the coefficients' reference area"),
])
_BUDGET_REF = "Eq. 3.15-3.19"
_FIRST_STAGE_FLIGHT = _summary("first_stage_trajectory", [
    ("staging.time_s", "s", True, "from brake release"),
    ("staging.altitude_km", "km", True, "altitude at staging"),
    ("staging.velocity_m_s", "m/s", True, "Earth-relative speed at staging"),
    ("staging.flight_path_angle_deg", "deg", True, "flight-path angle at staging"),
    ("staging.downrange_km", "km", True, "downrange from the runway at staging"),
    ("first_stage.delta_v_m_s.flight_velocity", "m/s", True, "speed at staging", _BUDGET_REF),
    ("first_stage.delta_v_m_s.gravity_loss", "m/s", True, "gravity loss", _BUDGET_REF),
    ("first_stage.delta_v_m_s.aerodynamic_loss", "m/s", True, "drag loss", _BUDGET_REF),
    ("first_stage.delta_v_m_s.pressure_loss", "m/s", True, "back-pressure loss", _BUDGET_REF),
    ("first_stage.delta_v_m_s.steering_loss", "m/s", True, "steering loss", _BUDGET_REF),
    ("first_stage.delta_v_m_s.total", "m/s", True, "ideal rocket delta-V", _BUDGET_REF),
    ("first_stage.delta_v_m_s.other_loss", "m/s", False, "forces outside those equations (rolling friction)"),
    ("return.reentry_downrange_km", "km", True, "downrange at the end of the re-entry"),
    ("return.peak_heat_flux_kW_m2", "kW/m**2", True, "stagnation-point heat flux", "Eq. 3.7"),
    ("return.altitude_after_reentry_km", "km", True, "altitude after the pull-out"),
    ("return.max_dynamic_pressure_kPa", "kPa", True, "highest dynamic pressure of the flight"),
    ("return.max_load_factor", None, True, "(L cos a + D sin a) / (m g0)"),
    ("return.min_reentry_altitude_km", "km", False, "lowest altitude of the dive (re-entry and turn)"),
    ("return.reentry_floor_margin_km", "km", False, "min_reentry_altitude_km - trajectory.reentry.floor_altitude_km"),
    ("return.glide_start_downrange_km", "km", True, "downrange where the glide back starts"),
    ("return.effective_gliding_range_km", "km", True, "distance covered in the glide"),
    ("return.downrange_at_landing_km", "km", True, "where the vehicle lands; <= 0 = back on (or behind) the runway"),
    ("return.returns_to_runway", "bool", True, "downrange at landing <= 0"),
    ("return.landing_ground_run_m", "m", True, "landing ground run"),
    ("return.takeoff_ground_run_m", "m", True, "take-off ground run"),
])
_UPPER_STAGE_FLIGHT = _summary("upper_stage_trajectory", [
    ("upper_stage.delta_v_m_s.flight_velocity", "m/s", True, "orbital speed gained", _BUDGET_REF),
    ("upper_stage.delta_v_m_s.gravity_loss", "m/s", True, "gravity loss", _BUDGET_REF),
    ("upper_stage.delta_v_m_s.steering_loss", "m/s", True, "steering loss", _BUDGET_REF),
    ("upper_stage.delta_v_m_s.total", "m/s", True, "ideal delta-V", _BUDGET_REF),
    ("upper_stage.orbit.apogee_altitude_km", "km", True, "apogee altitude"),
    ("upper_stage.orbit.perigee_altitude_km", "km", True, "perigee altitude"),
    ("upper_stage.orbit.inclination_deg", "deg", True, "orbit inclination"),
    ("upper_stage.orbit.reached", "bool", True, "the target orbit, with the coast above the floor and propellant >= 0"),
    ("upper_stage.propellant_remaining_kg", "kg", True, "propellant left in orbit; negative = virtual propellant"),
    ("upper_stage.ideal_delta_v_m_s", "m/s", False, "Isp g0 ln(m0 / m_end)", "Eq. 3.15"),
    ("upper_stage.burn_durations_s.burn_1", "s", False, "first burn"),
    ("upper_stage.burn_durations_s.coast", "s", False, "coast to apogee"),
    ("upper_stage.burn_durations_s.burn_2", "s", False, "circularisation burn"),
    ("upper_stage.yaw_loss_estimate_m_s", "m/s", False, "cost of nulling the cross-track velocity at staging"),
    ("upper_stage.launch_azimuth_deg.inertial", "deg", False, "inertial launch azimuth", "Eq. 3.22"),
    ("upper_stage.launch_azimuth_deg.relative", "deg", False, "Earth-relative launch azimuth", "Eq. 3.23"),
    ("upper_stage.coast_floor_margin_km", "km", False, "min_altitude_km - coast_floor_altitude_km"),
    ("upper_stage.min_altitude_km", "km", False, "lowest altitude of the coast to apogee"),
    ("upper_stage.cutoff_flight_path_angle_deg", "deg", False, "flight-path angle at the end of burn 1"),
])
# scaling references of the first-stage flight's outputs (components/first_stage_trajectory.py),
# in the key's units: about the size of each quantity
_FLIGHT_REFS = {
    "staging.time_s": 1.0, "staging.altitude_km": 100.0, "staging.velocity_m_s": 1000.0,
    "staging.flight_path_angle_deg": math.degrees(1.0), "staging.downrange_km": 10.0,  # 1 rad
    "return.reentry_downrange_km": 100.0, "return.peak_heat_flux_kW_m2": 100.0,
    "return.altitude_after_reentry_km": 10.0, "return.max_dynamic_pressure_kPa": 10.0, "return.max_load_factor": 1.0,
    "return.min_reentry_altitude_km": 10.0, "return.reentry_floor_margin_km": 10.0,
    "return.glide_start_downrange_km": 100.0, "return.effective_gliding_range_km": 100.0,
    "return.downrange_at_landing_km": 100.0, "return.returns_to_runway": 1.0, "return.landing_ground_run_m": 100.0,
    "return.takeoff_ground_run_m": 100.0,
    **{f"first_stage.delta_v_m_s.{k}": 1000.0 for k in ("flight_velocity", "gravity_loss", "aerodynamic_loss",
                                                          "pressure_loss", "steering_loss", "total", "other_loss")},
}
_FIRST_STAGE_FLIGHT = tuple(dataclasses.replace(q, ref=_FLIGHT_REFS.get(q.key)) for q in _FIRST_STAGE_FLIGHT)
# guidance "optimal" only: the two parameters of the linear-tangent law
STEERING_LAW = _summary("upper_stage_trajectory", [
    ("upper_stage.steering_law.pitch_at_staging_deg", "deg", False, "pitch at staging"),
    ("upper_stage.steering_law.pitch_300_s_after_staging_deg", "deg", False, "pitch 300 s after staging"),
])
# the stage figures of the printed report (tsto_mdo.reporting.summary), in its order: key within
# a stage -> short name
_STAGE_LABELS = {
    "total_mass_kg": "total mass", "dry_mass_kg": "dry mass", "propellant_mass_kg": "propellant mass",
    "payload_mass_kg": "payload mass", "propellant_mass_fraction": "propellant mass fraction",
    "thrust_vac_kN": "thrust vacuum", "thrust_sl_kN": "thrust sea level", "isp_vac_s": "Isp vacuum",
    "isp_sl_s": "Isp sea level", "fuselage_length_m": "fuselage / stage length", "length_m": "stage length",
    "wing_area_m2": "wing area"}
_VEHICLE = tuple(dataclasses.replace(q, label=_STAGE_LABELS.get(q.key.split(".", 1)[1], "")) for q in _VEHICLE)


def stage_report_rows() -> list[tuple[str, str]]:
    """(report label, key within a stage) of the stage figures the printed report shows."""
    rows = []
    for leaf in _STAGE_LABELS:
        q = next(q for q in _VEHICLE if q.key in (f"first_stage.{leaf}", f"upper_stage.{leaf}"))
        rows.append((q.report_label, leaf))
    return rows


SUMMARY = _VEHICLE + _AERO + _FIRST_STAGE_FLIGHT + _UPPER_STAGE_FLIGHT + STEERING_LAW
ENTRIES: dict[str, Quantity] = {**_CASE_KEYS, **{q.key: q for q in SUMMARY}}


def template(key: str) -> str:
    """A key path with its item index written ``[i]``: one template per variable."""
    return re.sub(r"\[\d+\]", "[i]", key)


def lookup(key: str) -> Quantity:
    """The entry of a key path (an item index ``[2]`` is looked up as ``[i]``); KeyError if none."""
    return ENTRIES[template(key)]


def known(key: str) -> bool:
    """Whether ``key`` is a case or summary key path of the registry."""
    return template(key) in ENTRIES


def summary_keys(discipline: str | None = None) -> tuple[str, ...]:
    """The summary keys read from the model in every run (of one discipline), in the
    summary's order; the steering law's (:data:`STEERING_LAW`) are not among them."""
    return tuple(q.key for q in SUMMARY if discipline in (None, q.discipline) and q not in STEERING_LAW)


def contract(discipline: str | None = None) -> dict[str, list[str]]:
    """Section -> its keys (objects by name) that every completed run summary has (those one
    discipline computes)."""
    out: dict[str, list[str]] = {}
    for q in SUMMARY:
        if q.contract and discipline in (None, q.discipline):
            section, name = q.key.split(".")[:2]
            if name not in out.setdefault(section, []):
                out[section].append(name)
    return out


# --------------------------------------------------------------------------- constraints
# summary keys written in several modules
DOWNRANGE_AT_LANDING = "return.downrange_at_landing_km"
PROPELLANT_REMAINING = "upper_stage.propellant_remaining_kg"
COAST_FLOOR_MARGIN = "upper_stage.coast_floor_margin_km"
REENTRY_FLOOR_MARGIN = "return.reentry_floor_margin_km"
CUTOFF_FLIGHT_PATH_ANGLE = "upper_stage.cutoff_flight_path_angle_deg"
PEAK_HEAT_FLUX = "return.peak_heat_flux_kW_m2"
MAX_DYNAMIC_PRESSURE = "return.max_dynamic_pressure_kPa"
MAX_LOAD_FACTOR = "return.max_load_factor"
LANDING_GROUND_RUN = "return.landing_ground_run_m"
PROPELLANT_MASS_FRACTION = "upper_stage.propellant_mass_fraction"


@dataclass(frozen=True)
class Requirement:
    """A mission constraint on a summary key: bound, scaling reference and the row's label."""
    key: str
    lower: float | None
    upper: float | None
    ref: float  # the optimizer's scaling, in the key's units
    label: str  # the summary's constraint row names it "<label> [<units>] <= <bound>"

    @property
    def row_name(self) -> str:
        units = SHOWN_UNITS.get(lookup(self.key).units, lookup(self.key).units)
        bound = f"<= {self.upper:g}" if self.upper is not None else f">= {self.lower:g}"
        return f"{self.label} [{units}] {bound}" if units else f"{self.label} {bound}"


REQUIREMENTS = {r.key: r for r in (
    Requirement(DOWNRANGE_AT_LANDING, None, 0.0, 10.0, "downrange at landing"),
    Requirement(PROPELLANT_REMAINING, 0.0, None, 10.0, "upper-stage propellant remaining"),
    Requirement(COAST_FLOOR_MARGIN, 0.0, None, 1.0, "upper-stage coast-floor margin"),
    Requirement(REENTRY_FLOOR_MARGIN, 0.0, None, 1.0, "re-entry floor margin"),
    # the optimizer's stand-in for the coast floor under steering steps (tsto_mdo.drivers.optimize):
    # burn 1 ending climbing keeps the coast far above the floor; not a row of the summary
    Requirement(CUTOFF_FLIGHT_PATH_ANGLE, 0.0, None, 5.0, "upper-stage cut-off flight-path angle"),
)}
# the [limits] keys: summary key capped -> attribute of tsto_mdo.case.Limits (0 = off)
LIMITS = ((PEAK_HEAT_FLUX, "max_heat_flux_kW_m2"), (MAX_DYNAMIC_PRESSURE, "max_dynamic_pressure_kPa"),
          (MAX_LOAD_FACTOR, "max_load_factor"), (LANDING_GROUND_RUN, "runway_length_m"))
