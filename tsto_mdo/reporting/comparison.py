"""Thesis tables beside ours: one row per published number, with the difference in percent.

Every numeric entry of a covered thesis table becomes a :class:`Row` -- when the model has
no counterpart or the case failed, the row says so instead of disappearing. Sensitivity
tables (4.2-4.5, 4.7) also compare the sign of each change from the baseline.

``lookup(study, label, output)`` supplies our numbers (a DOE output name of
:data:`tsto_mdo.drivers.doe_records.OUTPUTS`, NaN when not computed); ``config_value(study, label,
key)`` an input of the case as run (a dotted case key).

Each row is classed input / calibrated / predicted (:mod:`.row_classes`) and, where a test
holds that quantity to the thesis, checked against the same tolerance (:mod:`.tolerances`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from .row_classes import PREDICTED, Rule, classify
from .tolerances import TOLERANCE_REFERENCE, rel_tol

Lookup = Callable[[str, str, str], float]


@dataclass
class Row:
    table: str
    column: str  # the variant / case the value belongs to
    quantity: str  # the thesis key
    thesis: float
    ours: float
    note: str = ""
    thesis_base: float | None = None  # baseline values of a sensitivity row
    ours_base: float | None = None
    key: str = ""  # the thesis key: ``quantity``, or "<stage>_delta_v.<term>" for a budget row
    published: float | None = None  # Table 3.1: the published (Maddock et al.) figure
    study: str = ""  # where ours comes from: the study (cases/studies/<study>.toml) and case label
    label: str = ""

    def __post_init__(self):
        self.key = self.key or self.quantity

    @property
    def rule(self) -> Rule:
        """Its classification rule (row_classes.RULES): input, calibrated or predicted."""
        return classify(self.table, self.column, self.key)

    @property
    def cls(self) -> str:
        return self.rule.cls

    @property
    def tolerance(self) -> float | None:
        """The relative tolerance the tests hold this quantity to (None: no test does)."""
        return rel_tol(self.key, self.table)

    @property
    def reference(self) -> float:
        """The figure the tests compare with: the thesis's, or Table 3.1's published one."""
        if TOLERANCE_REFERENCE.get(self.table) == "published" and self.published is not None:
            return self.published
        return self.thesis

    @property
    def within_tolerance(self) -> bool | None:
        """|ours - reference| <= tol |reference| (None: no tolerance, or not computed)."""
        tol = self.tolerance
        if tol is None or not _finite(self.ours):
            return None
        return abs(self.ours - self.reference) <= tol * abs(self.reference)

    @property
    def diff_pct(self) -> float:
        if not _finite(self.ours) or self.thesis == 0:
            return math.nan
        return 100.0 * (self.ours - self.thesis) / abs(self.thesis)

    @property
    def thesis_change_pct(self) -> float:
        return _change(self.thesis, self.thesis_base)

    @property
    def ours_change_pct(self) -> float:
        return _change(self.ours, self.ours_base)

    @property
    def sign_agrees(self) -> bool | None:
        """Same sign of the change from baseline (None: not a sensitivity row or not computed)."""
        a, b = self.thesis_change_pct, self.ours_change_pct
        if not (_finite(a) and _finite(b)):
            return None
        return math.copysign(1, a) == math.copysign(1, b) if (a != 0 and b != 0) else (a == b)


def _finite(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def _change(x, base) -> float:
    if not (_finite(x) and _finite(base)) or base == 0:
        return math.nan
    return 100.0 * (x - base) / abs(base)


# thesis key (inside a case / baseline table) -> DOE output, with a scale (pct of fractions)
_KEYS = {
    "first_stage.total_mass_kg": ("first_stage.total_mass_kg", 1.0),
    "first_stage.dry_mass_kg": ("first_stage.dry_mass_kg", 1.0),
    "first_stage.propellant_mass_kg": ("first_stage.propellant_mass_kg", 1.0),
    "first_stage.thrust_kN": ("first_stage.thrust_vac_kN", 1.0),
    "first_stage.isp_s": ("first_stage.isp_vac_s", 1.0),
    "first_stage.propellant_mass_fraction_pct": ("first_stage.propellant_mass_fraction", 100.0),
    "upper_stage.total_mass_kg": ("upper_stage.total_mass_kg", 1.0),
    "upper_stage.dry_mass_kg": ("upper_stage.dry_mass_kg", 1.0),
    "upper_stage.propellant_mass_kg": ("upper_stage.propellant_mass_kg", 1.0),
    "upper_stage.payload_mass_kg": ("upper_stage.payload_mass_kg", 1.0),
    "upper_stage.thrust_kN": ("upper_stage.thrust_vac_kN", 1.0),
    "upper_stage.isp_s": ("upper_stage.isp_vac_s", 1.0),
    "upper_stage.propellant_mass_fraction_pct": ("upper_stage.propellant_mass_fraction", 100.0),
    "staging_flight_path_angle_deg": ("staging.flight_path_angle_deg", 1.0),
    "glide_ratio_subsonic": ("aero.max_lift_to_drag_subsonic", 1.0),
    "effective_gliding_range_km": ("return.effective_gliding_range_km", 1.0),
    "altitude_retained_after_reentry_km": ("return.altitude_after_reentry_km", 1.0),
    "orbit_inclination_deg": ("upper_stage.orbit.inclination_deg", 1.0),
    "wing.span_m": ("first_stage.wing_span_m", 1.0),
    "wing.reference_area_m2": ("first_stage.wing_area_m2", 1.0),
    "wing.aspect_ratio": ("first_stage.wing_aspect_ratio", 1.0),
    "fuselage.length_m": ("first_stage.fuselage_length_m", 1.0),
    "first_stage_vacuum_thrust_kN_haex": ("first_stage.thrust_vac_kN", 1.0),
    "ascent_downrange_km": ("staging.downrange_km", 1.0),
}
# thesis key -> case-file key of an input (the value the case was run with)
_INPUTS = {
    "orbit_altitude_km": ("mission.orbit_altitude_km", 1.0),
    "launch_altitude_km": ("mission.launch_site.elevation_m", 1e-3),
    "launch_latitude_deg": ("mission.launch_site.latitude_deg", 1.0),
    "wing.root_chord_m": ("first_stage.wing.panels[0].root_chord_m", 1.0),
    "wing.tip_chord_m": ("first_stage.wing.panels[0].tip_chord_m", 1.0),
    "wing.le_sweep_deg": ("first_stage.wing.panels[0].le_sweep_deg", 1.0),
    "fuselage.diameter_m": ("first_stage.fuselage.diameter_m", 1.0),
    "reentry_reference_heat_flux_kW_m2": ("trajectory.reentry.reference_heat_flux_kW_m2", 1.0),
    "takeoff_max_aoa_deg": ("trajectory.takeoff.max_aoa_landing_gear_deg", 1.0),
    "turn.aoa_deg": ("trajectory.turn.aoa_deg", 1.0),
    "turn.bank_deg": ("trajectory.turn.bank_deg", 1.0),
    "screen_height_ft": ("trajectory.takeoff.screen_height_ft", 1.0),
    "atmosphere_entry_altitude_km": ("trajectory.reentry.entry_altitude_km", 1.0),
    "initial_flight_path_angle_deg": ("trajectory.reverse_takeoff.initial_flight_path_angle_deg", 1.0),
    "pitch_over_altitude_km": ("trajectory.reverse_takeoff.pitch_over_altitude_km", 1.0),
}
# "<output>_change_pct" keys: change of a DOE output from the baseline case, in percent
_CHANGES = {
    "first_stage_aerodynamic_loss_change_pct": "first_stage.delta_v_m_s.aerodynamic_loss",
    "first_stage_dry_mass_change_pct": "first_stage.dry_mass_kg",
    "upper_stage_flight_velocity_change_pct": "upper_stage.delta_v_m_s.flight_velocity",
    "upper_stage_gravity_loss_change_pct": "upper_stage.delta_v_m_s.gravity_loss",
}
FS_BUDGET = ("flight_velocity", "gravity_loss", "aerodynamic_loss", "pressure_loss", "steering_loss", "total")
US_BUDGET = ("flight_velocity", "gravity_loss", "steering_loss", "total")

CASE_STUDIES = "case_studies"


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, float]]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _flatten(v, key + ".")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((key, float(v)))
    return out


def _case_rows(table, column, entries, study, label, lookup, config_value, *, base_label="baseline",
               skip=()) -> list[Row]:
    """Rows of one case column: entries are (thesis key, value)."""
    rows = []
    for key, value in entries:
        if key in skip:
            continue
        note = ""
        if key in _KEYS:
            out, scale = _KEYS[key]
            ours = lookup(study, label, out) * scale
            if key.endswith("thrust_kN") or key.endswith("isp_s"):
                note = "vacuum"
        elif key in _INPUTS:
            ck, scale = _INPUTS[key]
            ours = config_value(study, label, ck) * scale
            note = "case value"  # read from the case as run, not a model output
        elif key in _CHANGES:
            out = _CHANGES[key]
            ours = _change(lookup(study, label, out), lookup(study, base_label, out))
            note = f"change of {out} from the baseline"
        elif key == "extra_gliding_range_km":
            out = "return.effective_gliding_range_km"
            ours = lookup(study, label, out) - lookup(study, base_label, out)
            note = "effective gliding range minus the baseline's"
        else:
            ours, note = math.nan, "no model counterpart"
        if not _finite(ours) and not note:
            note = "not computed (case failed)"
        elif not _finite(ours) and note in ("vacuum", "case value"):
            note += "; not computed (case failed)"
        rows.append(Row(table, column, key, value, ours, note, study=study, label=label))
    return rows


def _budget_rows(table, column, thesis_budget, thesis_base, study, label, lookup, prefix, terms,
                 base_study=None) -> list[Row]:
    rows = []
    for term in terms:
        if term not in thesis_budget:
            continue
        out = f"{prefix}.delta_v_m_s.{term}"
        bs = base_study or study
        ours = lookup(study, label, out)
        rows.append(Row(table, column, term, thesis_budget[term], ours,
                        "" if _finite(ours) else "not computed (case failed)",
                        thesis_base=None if thesis_base is None else thesis_base.get(term),
                        ours_base=None if thesis_base is None else lookup(bs, "baseline", out),
                        key=f"{prefix}_delta_v.{term}", study=study, label=label))
    return rows


SENSITIVITIES = (
    # table, thesis list, variant key, study, label format, stage
    ("Table 4.2", "sensitivity_aspect_ratio", "aspect_ratio_factor", "aspect_ratio", "AR x{:g}", "first_stage"),
    ("Table 4.3", "sensitivity_wing_area", "area_factor", "wing_area", "S x{:g}", "first_stage"),
    ("Table 4.4", "sensitivity_sweep", "le_sweep_deg", "sweep", "sweep {:g}", "first_stage"),
    ("Table 4.5", "sensitivity_staging_angle", "staging_flight_path_angle_deg", "staging_angle", "gamma {:g}",
     "upper_stage"),
)
SPACEPORT_LABELS = {"Oamaru Airport": "Oamaru", "Pukaki Airport": "Pukaki", "Rostock-Laage": "Rostock-Laage",
                    "Spaceport Colorado": "Colorado", "Midland Air & Spaceport": "Midland"}
CASE_TABLES = (
    ("Table 5.1", "case_alternative_wing", "alternative wing"),
    ("Table 5.2", "case_parallel_fuselage", "parallel fuselage"),
    ("Reverse take-off table (5.3)", "case_reverse_takeoff", "reverse take-off"),
)


def build_tables(thesis: dict, lookup: Lookup, config_value) -> "dict[str, list[Row]]":
    """Every covered thesis table -> its rows (thesis value, ours, note)."""
    tables: dict[str, list[Row]] = {}
    # Table 3.1: the thesis model column (the published Maddock figures in the note)
    mad = thesis["maddock_validation"]
    rows = []
    for stage in ("first_stage", "upper_stage"):
        for key, pair in mad[stage].items():
            k = f"{stage}.{key}"
            r = _case_rows("Table 3.1", "Maddock validation", [(k, pair["thesis_model"])], CASE_STUDIES,
                           "maddock", lookup, config_value)[0]
            r.note = (r.note + "; " if r.note else "") + f"published {pair['published']:g}"
            r.published = float(pair["published"])
            rows.append(r)
    tables["Table 3.1"] = rows

    base = thesis["baseline"]
    entries = [(k, v) for k, v in _flatten(base) if not k.startswith(("first_stage_delta_v", "upper_stage_delta_v"))]
    table41 = [e for e in entries if e[0].split(".")[0] in
               ("orbit_altitude_km", "orbit_inclination_deg", "launch_altitude_km", "launch_latitude_deg",
                "staging_flight_path_angle_deg", "wing", "fuselage", "first_stage", "upper_stage")]
    tables["Table 4.1"] = _case_rows("Table 4.1", "baseline", table41, CASE_STUDIES, "baseline", lookup,
                                     config_value)
    text = [e for e in entries if e not in table41]
    tables["Baseline figures in the text"] = _case_rows("Baseline figures in the text", "baseline", text,
                                                        CASE_STUDIES, "baseline", lookup, config_value)

    fs_base, us_base = base["first_stage_delta_v"], base["upper_stage_delta_v"]
    for table, key, var, study, fmt, stage in SENSITIVITIES:
        tb = fs_base if stage == "first_stage" else us_base
        terms = FS_BUDGET if stage == "first_stage" else US_BUDGET
        rows = _budget_rows(table, "baseline", tb, None, study, "baseline", lookup, stage, terms)
        for entry in thesis[key]:
            label = fmt.format(entry[var])
            rows += _budget_rows(table, label, entry[f"{stage}_delta_v"], tb, study, label, lookup, stage, terms)
        tables[table] = rows

    rows = []
    for site in thesis["spaceport"]:
        label = SPACEPORT_LABELS.get(site["name"], site["name"])
        rows += _budget_rows("Table 4.7", label, site["upper_stage_delta_v"], us_base, "spaceports", label,
                             lookup, "upper_stage", US_BUDGET, base_study="staging_angle")
    tables["Table 4.7"] = rows

    for table, key, label in CASE_TABLES:
        tables[table] = _case_rows(table, label, _flatten(thesis[key]), CASE_STUDIES, label, lookup,
                                   config_value)
    rows = []
    for entry in thesis["case_boostback"]:
        label = f"boostback {entry['reserve_pct']:g}%"
        rows += _case_rows("Table 5.4", label, _flatten(entry), CASE_STUDIES, label, lookup, config_value,
                           skip=("reserve_pct",))
    tables["Table 5.4"] = rows
    return tables


def expected_row_count(thesis: dict) -> dict[str, int]:
    """How many rows each table must have: one per numeric thesis entry (the no-gap check)."""
    base = thesis["baseline"]
    n_base = len([k for k, _ in _flatten(base) if not k.startswith(("first_stage_delta_v", "upper_stage_delta_v"))])
    n41 = len([k for k, _ in _flatten(base) if k.split(".")[0] in
               ("orbit_altitude_km", "orbit_inclination_deg", "launch_altitude_km", "launch_latitude_deg",
                "staging_flight_path_angle_deg", "wing", "fuselage", "first_stage", "upper_stage")])
    out = {"Table 3.1": sum(len(thesis["maddock_validation"][s]) for s in ("first_stage", "upper_stage")),
           "Table 4.1": n41, "Baseline figures in the text": n_base - n41}
    for table, key, _var, _study, _fmt, stage in SENSITIVITIES:
        b = base[f"{stage}_delta_v"]
        out[table] = len(b) + sum(len(e[f"{stage}_delta_v"]) for e in thesis[key])
    out["Table 4.7"] = sum(len(s["upper_stage_delta_v"]) for s in thesis["spaceport"])
    for table, key, _label in CASE_TABLES:
        out[table] = len(_flatten(thesis[key]))
    out["Table 5.4"] = sum(len(_flatten(e)) - 1 for e in thesis["case_boostback"])
    return out


def _num(x, fmt="{:.1f}") -> str:
    return fmt.format(x) if _finite(x) else "n/a"


def _smart(x) -> str:
    if not _finite(x):
        return "n/a"
    ax = abs(x)
    return f"{x:.0f}" if ax >= 1000 else (f"{x:.1f}" if ax >= 10 else f"{x:.3g}")


def _tol_cells(r: Row) -> str:
    """The test tolerance [%] and, for a predicted row, whether ours is within it."""
    tol = r.tolerance
    tol_s = "-" if tol is None else f"{100 * tol:g}"
    if r.cls != PREDICTED or tol is None:
        within = "-"
    else:
        within = {True: "yes", False: "**no**", None: "n/a"}[r.within_tolerance]
    return f"{tol_s} | {within}"


def markdown_table(rows: list[Row]) -> str:
    """A markdown table; sensitivity rows get the change columns and the sign check.

    Every row shows its class (input / calibrated: the input / predicted), the tolerance
    the tests hold that quantity to (tol %, "-" if none) and, for a predicted row, whether
    ours is within it.
    """
    sens = any(r.thesis_base is not None for r in rows)
    if sens:
        head = ("| case | quantity | class | thesis | ours | diff % | tol % | within | thesis change % | "
                "our change % | sign agrees |\n"
                "| :--- | :--- | :--- | ---: | ---: | ---: | ---: | :---: | ---: | ---: | :---: |")
    else:
        head = ("| case | quantity | class | thesis | ours | diff % | tol % | within | note |\n"
                "| :--- | :--- | :--- | ---: | ---: | ---: | ---: | :---: | :--- |")
    lines = [head]
    for r in rows:
        common = (f"| {r.column} | {r.quantity} | {r.rule.label} | {_smart(r.thesis)} | {_smart(r.ours)} | "
                  f"{_num(r.diff_pct)} | {_tol_cells(r)} |")
        if sens:
            agrees = {True: "yes", False: "**no**", None: "-"}[r.sign_agrees]
            lines.append(f"{common} {_num(r.thesis_change_pct)} | {_num(r.ours_change_pct)} | {agrees} |")
        else:
            lines.append(f"{common} {r.note} |")
    return "\n".join(lines)


@dataclass
class ClassCounts:
    """How many report rows of each class; of the predicted, how many match the thesis."""
    total: int
    by_class: dict
    predicted_computed: int
    predicted_with_tolerance: int  # computed, and some test holds the quantity to the thesis
    predicted_within: int

    def sentence(self) -> str:
        c = self.by_class
        return (f"{self.total} thesis numbers: {c.get('input', 0)} inputs, {c.get('calibrated', 0)} "
                f"calibrated, {c.get(PREDICTED, 0)} predicted. Of the {c.get(PREDICTED, 0)} predicted, "
                f"{self.predicted_computed} computed; {self.predicted_with_tolerance} of those have a test "
                f"tolerance and {self.predicted_within} are within it")


def class_counts(tables: "dict[str, list[Row]]") -> ClassCounts:
    rows = [r for rs in tables.values() for r in rs]
    by_class: dict = {}
    for r in rows:
        by_class[r.cls] = by_class.get(r.cls, 0) + 1
    pred = [r for r in rows if r.cls == PREDICTED and _finite(r.ours)]
    with_tol = [r for r in pred if r.tolerance is not None]
    return ClassCounts(len(rows), by_class, len(pred), len(with_tol),
                       sum(1 for r in with_tol if r.within_tolerance))
