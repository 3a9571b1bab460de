"""What each number of the reproduction report is: an input, a calibration or a prediction.

A thesis number our model reproduces only because the case file sets it, or because an
input was chosen to make it match, says nothing about the model. Every report row is put in
one class by the table :data:`RULES` below (by quantity, and by table and case where the
class depends on them):

- ``input``: ours is a case input, or follows from inputs alone (the planform's area), or
  is a target the model is steered to (the staging angle ends the ascent; the orbit);
- ``calibrated``: a case input that the thesis does not print was chosen so that this
  number matches it (cases/baseline.toml and the case files say which and why); the rule
  names that input;
- ``predicted``: everything else, the model's own result.

The report's summary counts only the predicted numbers. Each row must match exactly one
rule (:func:`classify` raises otherwise; tests/test_report_classes.py checks every row).
"""
from __future__ import annotations

from dataclasses import dataclass
from fnmatch import fnmatchcase

INPUT, CALIBRATED, PREDICTED = "input", "calibrated", "predicted"
CLASSES = (INPUT, CALIBRATED, PREDICTED)

# which cases (report columns) a rule covers: the baseline case as run in any study (the
# column "baseline"), every other case, or all
ALL, BASELINE, OTHERS = "all", "baseline", "others"


@dataclass(frozen=True)
class Rule:
    keys: tuple[str, ...]  # thesis keys (fnmatch patterns); budget terms as "<stage>_delta_v.<term>"
    cls: str
    inputs: tuple[str, ...] = ()  # the case keys it echoes or that were calibrated on it
    why: str = ""
    cases: str = ALL
    tables: tuple[str, ...] = ()  # only these thesis tables (empty: any)

    def matches(self, table: str, column: str, key: str) -> bool:
        if self.tables and table not in self.tables:
            return False
        if self.cases != ALL and (column == "baseline") != (self.cases == BASELINE):
            return False
        return any(fnmatchcase(key, p) for p in self.keys)

    @property
    def label(self) -> str:
        """The class as the report shows it, with the case input it rests on."""
        return f"{self.cls}: {', '.join(self.inputs)}" if self.inputs else self.cls


def _input(key: str, case_key: str, why: str = "set by the case file") -> Rule:
    return Rule((key,), INPUT, (case_key,), why)


CHAPTER_5 = ("Table 5.1", "Table 5.2", "Reverse take-off table (5.3)", "Table 5.4")
_ENGINE = "the engine is sized to the table: mass flow = F / (Isp g0), exit diameter solved for the Isp"
_Q_DIVE = ("the one calibrated structural input: q_L chosen so that the baseline's dry mass is "
           "Table 4.1's 6998 kg (cases/baseline.toml)")

RULES: tuple[Rule, ...] = (
    # ------------------------------------------------------------------ inputs
    _input("first_stage.propellant_mass_kg", "first_stage.propellant_mass_kg"),
    _input("upper_stage.propellant_mass_kg", "upper_stage.propellant_mass_kg"),
    _input("upper_stage.payload_mass_kg", "mission.payload_mass_kg"),
    _input("staging_flight_path_angle_deg", "trajectory.staging_flight_path_angle_deg",
           "the ascent ends when the flight-path angle reaches it (an event threshold)"),
    _input("orbit_altitude_km", "mission.orbit_altitude_km"),
    _input("orbit_inclination_deg", "mission.orbit_inclination_deg",
           "'sso': Eq. 3.20-3.21 give the target, the upper stage is steered into it"),
    _input("launch_altitude_km", "mission.launch_site.elevation_m"),
    _input("launch_latitude_deg", "mission.launch_site.latitude_deg"),
    _input("wing.span_m", "first_stage.wing.panels[0].span_m"),
    _input("wing.root_chord_m", "first_stage.wing.panels[0].root_chord_m"),
    _input("wing.tip_chord_m", "first_stage.wing.panels[0].tip_chord_m"),
    _input("wing.le_sweep_deg", "first_stage.wing.panels[0].le_sweep_deg"),
    Rule(("wing.reference_area_m2", "wing.aspect_ratio"), INPUT,
         ("first_stage.wing.panels[0].span_m", "first_stage.wing.panels[0].root_chord_m",
          "first_stage.wing.panels[0].tip_chord_m"),
         "geometry of the input planform: S = b (c_r + c_t) / 2, AR = b^2 / S"),
    _input("fuselage.diameter_m", "first_stage.fuselage.diameter_m"),
    _input("reentry_reference_heat_flux_kW_m2", "trajectory.reentry.reference_heat_flux_kW_m2"),
    _input("takeoff_max_aoa_deg", "trajectory.takeoff.max_aoa_landing_gear_deg"),
    _input("turn.aoa_deg", "trajectory.turn.aoa_deg"),
    _input("turn.bank_deg", "trajectory.turn.bank_deg"),
    _input("screen_height_ft", "trajectory.takeoff.screen_height_ft"),
    _input("atmosphere_entry_altitude_km", "trajectory.reentry.entry_altitude_km"),
    _input("initial_flight_path_angle_deg", "trajectory.reverse_takeoff.initial_flight_path_angle_deg"),
    _input("pitch_over_altitude_km", "trajectory.reverse_takeoff.pitch_over_altitude_km"),
    # ------------------------------------------------------------------ calibrations
    # engines: every case file sizes its engines to the thesis's thrust and Isp
    Rule(("first_stage.thrust_kN", "first_stage.isp_s"), CALIBRATED,
         ("first_stage.engine.mass_flow_kg_s", "first_stage.engine.exit_diameter_m"), _ENGINE),
    Rule(("upper_stage.thrust_kN", "upper_stage.isp_s"), CALIBRATED,
         ("upper_stage.engine.mass_flow_kg_s", "upper_stage.engine.exit_diameter_m"), _ENGINE),
    Rule(("first_stage_vacuum_thrust_kN_haex",), CALIBRATED, ("first_stage.engine.mass_flow_kg_s",),
         "our thrust is sized to Table 4.1's 531 kN; this row compares it with Haex's 521 kN"),
    # the baseline's first-stage dry mass, and what follows from it with input propellant
    Rule(("first_stage.dry_mass_kg", "first_stage.total_mass_kg", "first_stage.propellant_mass_fraction_pct"),
         CALIBRATED, ("first_stage.structure.dive_dynamic_pressure_kPa",), _Q_DIVE, cases=BASELINE),
    # the baseline's first-stage budget: the exit area (chamber pressure at the calibrated
    # Isp) reproduces Table 4.2's pressure loss; the total is Tsiolkovsky's of the calibrated
    # Isp and masses (tests/test_first_stage.py checks that identity)
    Rule(("first_stage_delta_v.pressure_loss",), CALIBRATED, ("first_stage.engine.chamber_pressure_MPa",),
         "A_e = 1.005 m2 chosen to reproduce the 138.7 m/s of Table 4.2 (cases/baseline.toml)",
         cases=BASELINE),
    Rule(("first_stage_delta_v.total",), CALIBRATED,
         ("first_stage.engine.mass_flow_kg_s", "first_stage.structure.dive_dynamic_pressure_kPa"),
         "Isp g0 ln(m0 / m_f) of the calibrated Isp and dry mass and the input propellant",
         cases=BASELINE),
    # ------------------------------------------------------------------ predictions
    # a chapter-5 case: the mass model with the baseline's calibration (a total mass is mostly
    # the input propellant, so its relative error is the dry masses' diluted)
    Rule(("first_stage.dry_mass_kg", "first_stage.total_mass_kg", "first_stage.propellant_mass_fraction_pct"),
         PREDICTED, cases=OTHERS, tables=CHAPTER_5,
         why="the baseline's structural inputs, not re-calibrated on this case"),
    # the Maddock vehicle: not re-calibrated either; its planform is the X-34's scaled with the
    # fuselage (cases/maddock_validation.toml also reports the X-34-size alternative: -9.5 %)
    Rule(("first_stage.dry_mass_kg", "first_stage.total_mass_kg"), PREDICTED, tables=("Table 3.1",),
         why="propellant masses from the published column; dry masses the model's"),
    Rule(("upper_stage.dry_mass_kg", "upper_stage.total_mass_kg", "upper_stage.propellant_mass_fraction_pct"),
         PREDICTED, why="no upper-stage input is calibrated on a mass"),
    Rule(("fuselage.length_m",), PREDICTED),
    Rule(("glide_ratio_subsonic", "effective_gliding_range_km", "altitude_retained_after_reentry_km",
          "ascent_downrange_km", "extra_gliding_range_km"), PREDICTED),
    Rule(("*_change_pct",), PREDICTED, why="changes from the study's own baseline"),
    Rule(("first_stage_delta_v.flight_velocity", "first_stage_delta_v.gravity_loss",
          "first_stage_delta_v.aerodynamic_loss", "first_stage_delta_v.steering_loss"), PREDICTED),
    Rule(("first_stage_delta_v.pressure_loss", "first_stage_delta_v.total"), PREDICTED, cases=OTHERS,
         why="the change of a variant from the calibrated baseline is the model's"),
    # the steering profiles are grid-searched for the most propellant left, not fitted to
    # the thesis's steering loss (cases/baseline.toml, cases/studies/staging_angle.toml)
    Rule(("upper_stage_delta_v.*",), PREDICTED),
)


def matching_rules(table: str, column: str, key: str) -> list[Rule]:
    return [r for r in RULES if r.matches(table, column, key)]


def classify(table: str, column: str, key: str) -> Rule:
    """The one rule of :data:`RULES` for a report row (ValueError if none or several)."""
    found = matching_rules(table, column, key)
    if len(found) != 1:
        raise ValueError(f"{table} / {column} / {key}: {len(found)} classification rules match "
                         f"(tsto_mdo/reporting/row_classes.py must give exactly one)")
    return found[0]
