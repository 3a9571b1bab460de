"""The registry of quantities (tsto_mdo/registry.py): every entry's units agree with its key's
unit suffix (docs/case_file.md, docs/summary_json.md: "a key's unit is in its name"), case
defaults are the case dataclasses' own, and the summary's keys, its contract, the mission
constraints and the DOE columns all come from it."""
from __future__ import annotations

import re
from pathlib import Path

import openmdao.api as om
import pytest

from tsto_mdo import names, registry
from tsto_mdo.case import CaseConfig, load_case

ROOT = Path(__file__).resolve().parents[1]
# the longest suffix first: "_per_s" before "_s", "_kg_s" before "_s"
_BY_LENGTH = sorted(registry.SUFFIXES.items(), key=lambda kv: -len(kv[1]))


def _suffix_units(key: str) -> str | None:
    """The units a key's spelling says: the last path segment with a unit suffix."""
    for part in reversed(re.sub(r"\[i\]", "", key).split(".")):
        for units, suffix in _BY_LENGTH:
            if part.endswith(suffix) and len(part) > len(suffix):
                return units
    return None


@pytest.mark.parametrize("key", sorted(registry.ENTRIES))
def test_units_agree_with_the_key_suffix(key):
    q = registry.ENTRIES[key]
    assert q.units == _suffix_units(key), f"{key}: registry {q.units!r}, suffix says {_suffix_units(key)!r}"


def test_the_odd_suffixes_have_their_real_units():
    # the suffix parser read these as "s" and as dimensionless
    assert names.units("trajectory.reentry.heat_flux_gain_per_s") == "1/s"
    assert names.units("first_stage.tanks.pressurant_temperature_K") == "K"
    assert names.variable("first_stage.tanks.pressurant_temperature_K") == "first_stage:tanks:pressurant_temperature"
    # the units parse in OpenMDAO (a unit it does not know would fail add_input)
    for units in registry.SUFFIXES:
        om.convert_units(1.0, units, units)


def test_every_case_key_is_an_entry_with_the_dataclass_default():
    # a case with only its required keys holds every default (tsto_mdo/case.py)
    config = load_case({"case": {"name": "defaults"}, "first_stage": {"wing": {"panels": [
        {"root_chord_m": 5.0, "tip_chord_m": 1.5, "span_m": 10.0, "le_sweep_deg": 45.0}]}}})
    case_keys = set(names.schema_keys(CaseConfig))
    assert case_keys == {q.key for q in registry.CASE}
    checked = 0
    for key, value, _meta, _hint in names.case_leaves(config):
        if value == () and not registry.known(key):
            continue  # an empty list of tables (no surfaces): no item keys to check
        q = registry.lookup(key)
        if q.default is not registry.REQUIRED and "[" not in key:
            assert q.default == value, key
            checked += 1
    assert checked > 150


def test_every_case_key_has_a_description():
    # read from the field's spec(doc=...) in tsto_mdo/case.py; docs/case_file.md shows it
    empty = [q.key for q in registry.CASE if not q.description.strip()]
    assert not empty, "case keys without spec(doc=...) in tsto_mdo/case.py: " + ", ".join(empty)
    assert registry.lookup("trajectory.reentry.heat_flux_n1").description == "Eq. 3.7 density exponent"


def test_variables_follow_the_naming_rule_with_the_entry_units():
    assert names.variable("first_stage.wing.panels[1].span_m") == "first_stage:wing:panels:span"
    assert names.variable("first_stage.delta_v_m_s.gravity_loss") == "first_stage:delta_v:gravity_loss"
    assert names.units("first_stage.delta_v_m_s.gravity_loss") == "m/s"
    # summary keys that echo a case input name that input's variable
    assert names.variable("upper_stage.payload_mass_kg") == names.variable("mission.payload_mass_kg")
    with pytest.raises(KeyError, match="not a case or summary key"):
        names.variable("return.downrange_at_landing")  # no unit suffix: not a key


def test_contract_is_what_the_summary_page_marks_c():
    """docs/summary_json.md marks the contract keys C; the registry's are the same set."""
    text = (ROOT / "docs" / "summary_json.md").read_text()
    marked = set()
    for section, body in re.findall(r"^## `(\w+)`\n(.*?)(?=^## |\Z)", text, flags=re.M | re.S):
        for row in re.findall(r"^\| (.+?) \| C \|", body, flags=re.M):
            marked.update(f"{section}.{k}" for k in re.findall(r"`(\w+)`", row))
    contract = {f"{s}.{k}" for s, keys in registry.contract().items() for k in keys}
    assert marked == contract


def test_summary_keys_constraints_and_doe_columns_come_from_the_registry():
    from tsto_mdo.drivers.doe_records import DEFAULT_OUTPUTS, OUTPUTS
    from tsto_mdo.drivers.optimize import DEFAULT_CONSTRAINTS
    from tsto_mdo.groups.vehicle import VEHICLE_KEYS
    from tsto_mdo.reporting.mission_summary import FLIGHT_KEYS
    summary = {q.key for q in registry.SUMMARY}
    assert set(VEHICLE_KEYS + FLIGHT_KEYS) == summary
    assert set(OUTPUTS) == set(registry.summary_keys()) and set(DEFAULT_OUTPUTS) <= set(OUTPUTS)
    for name, lower, upper, ref in DEFAULT_CONSTRAINTS:
        r = registry.REQUIREMENTS[name]
        assert (lower, upper, ref) == (r.lower, r.upper, r.ref) and name in summary
    assert {key for key, _attr in registry.LIMITS} <= summary
    # every constraint the optimizer is given: mission requirements, load cap, [limits]
    from tsto_mdo.case import with_overrides
    from tsto_mdo.drivers.optimize import constraint_specs
    config = with_overrides(load_case(ROOT / "cases" / "baseline.toml"), {
        "trajectory.reentry.max_load_factor": 4.0, "limits.max_heat_flux_kW_m2": 200.0,
        "limits.runway_length_m": 3000.0, "upper_stage.guidance": "optimal", "upper_stage.steering": []})
    specs = {name: (lo, up, ref) for name, lo, up, ref in constraint_specs(config)}
    assert set(specs) <= summary
    assert specs[registry.COAST_FLOOR_MARGIN] == (0.0, None, registry.REQUIREMENTS[registry.COAST_FLOOR_MARGIN].ref)
    assert specs[registry.LANDING_GROUND_RUN] == (None, 3000.0, 3000.0)


def test_constraint_rows_are_named_by_their_requirement():
    from tsto_mdo.reporting.mission_summary import constraint_table
    config = load_case(ROOT / "cases" / "baseline.toml")
    summary = {"return": {"downrange_at_landing_km": 12.5},
               "upper_stage": {"propellant_remaining_kg": -3.0, "orbit": {"reached": False}}}
    rows = {r["name"]: r for r in constraint_table(summary, config)}
    land = rows[registry.REQUIREMENTS[registry.DOWNRANGE_AT_LANDING].row_name]
    assert land["name"] == "downrange at landing [km] <= 0"  # the row name docs/summary_json.md shows
    assert (land["margin"], land["passed"]) == (-12.5, False)
    prop = rows["upper-stage propellant remaining [kg] >= 0"]
    assert (prop["margin"], prop["passed"]) == (-3.0, False)


@pytest.mark.parametrize("raw, old, new", [
    ({"model": {"size_to_orbit": True}}, "model.size_to_orbit", "solver.size_to_orbit"),
    ({"model": {"rtol": 1e-4}}, "model.rtol", "solver.mission_loop.rtol"),
    ({"model": {}}, "model", "solver"),
    ({"solver": {"type": "newton"}}, "solver.type", "solver.mass_loop.type"),
])
def test_old_solver_keys_are_refused_with_the_new_name(raw, old, new):
    from tsto_mdo.case import RENAMED_KEYS, CaseError
    base = {"case": {"name": "old"}, "first_stage": {"wing": {"panels": [
        {"root_chord_m": 5.0, "tip_chord_m": 1.5, "span_m": 10.0, "le_sweep_deg": 45.0}]}}}
    with pytest.raises(CaseError, match=re.escape(f"key '{old}' was renamed: it is now '{new}'")):
        load_case({**base, **raw})
    assert RENAMED_KEYS[old] == new
    # every new name is a key (or table) of the format
    from tsto_mdo.case import key_paths
    assert set(RENAMED_KEYS.values()) <= set(key_paths())


def test_the_one_solver_section_reaches_the_solvers():
    from tsto_mdo.case import with_overrides
    from tsto_mdo.groups.vehicle import Vehicle
    config = with_overrides(load_case(ROOT / "cases" / "baseline.toml"),
                            {"solver.mass_loop.type": "newton", "solver.mass_loop.max_iterations": 7})
    prob = om.Problem(model=Vehicle(config=config), reports=False)
    prob.setup(check=False)
    solver = prob.model.mass_loop.nonlinear_solver
    assert isinstance(solver, om.NewtonSolver) and solver.options["maxiter"] == 7


@pytest.mark.parametrize("guidance", ["steps", "optimal"])
def test_every_summary_entry_names_a_variable_of_the_model(guidance):
    """Each summary key is read from the variable its entry names: an output of the Mission,
    or (an echo such as upper_stage.payload_mass_kg) a case input of it."""
    from tsto_mdo.case import with_overrides
    from tsto_mdo.groups.mission import mission_names
    config = load_case(ROOT / "cases" / "baseline.toml")
    if guidance == "optimal":
        config = with_overrides(config, {"upper_stage.guidance": "optimal", "upper_stage.steering": []})
    inputs, outputs = mission_names(config)
    inputs = {names.variable(k) for k in inputs}
    entries = registry.SUMMARY if guidance == "optimal" else [q for q in registry.SUMMARY
                                                             if q not in registry.STEERING_LAW]
    missing = [q.key for q in entries if q.variable not in outputs | inputs]
    assert not missing, missing


def test_one_separator_between_object_levels():
    """``:`` between object levels: no variable continues an object level with ``_``
    (``first_stage:fuselage_length`` beside ``first_stage:fuselage:diameter`` was one object
    spelt two ways)."""
    from tsto_mdo.groups.mission import Mission
    prob = om.Problem(model=Mission(config=load_case(ROOT / "cases" / "baseline.toml")), reports=False)
    prob.setup(check=False)
    variables = set(names.model_names(prob, "output")) | set(names.model_names(prob, "input"))
    levels = {":".join(v.split(":")[:i]) for v in variables for i in range(1, v.count(":") + 1)}
    assert {"first_stage:fuselage", "first_stage:wing", "first_stage:engine"} <= levels
    mixed = sorted(v for v in variables for level in levels if v.startswith(level + "_"))
    assert not mixed, mixed


def test_report_labels_come_from_the_entries():
    from tsto_mdo.reporting.summary import STAGE_ROWS
    labels = {key: label for label, key in STAGE_ROWS}
    # units shown as docs/summary_json.md spells them; a dimensionless figure as [-]
    assert labels["wing_area_m2"] == "wing area [m2]"
    assert labels["propellant_mass_fraction"] == "propellant mass fraction [-]"


def test_the_aero_table_computes_exactly_the_registry_aero_keys():
    """AeroTable.summary_figures (tsto_mdo/aero/table.py) fills the summary's aero keys."""
    import numpy as np
    from tsto_mdo.aero.table import AeroTable
    alpha = np.array([0.0, 5.0, 10.0])
    mach = np.array([0.3, 0.8, 2.0])
    cl = np.outer(np.ones(3), 0.08 * alpha)
    cd = 0.02 + 0.1 * cl**2
    table = AeroTable(mach=mach, alpha_deg=alpha, cl=cl, cd=cd, s_ref=50.0)
    figures = table.summary_figures()
    assert {f"aero.{k}" for k in figures} == set(registry.summary_keys("aero"))
    assert figures["reference_area_m2"] == 50.0


def test_the_optimisation_report_reads_the_case_objective():
    """tsto optimize's report shows the case's objective, not the propellant fraction whatever
    the objective (tsto_mdo/drivers/optimize.py, _summary_value)."""
    import math
    from tsto_mdo.drivers.optimize import _summary_value
    summary = {"first_stage": {"total_mass_kg": 43210.0}, "upper_stage": {"propellant_mass_fraction": 0.9}}
    assert _summary_value(summary, "first_stage.total_mass_kg") == 43210.0
    assert _summary_value(summary, registry.PROPELLANT_MASS_FRACTION) == 0.9
    assert math.isnan(_summary_value(summary, registry.DOWNRANGE_AT_LANDING))  # not computed


def test_the_first_stage_flight_outputs_are_the_registry_keys_with_their_refs():
    # components/first_stage_trajectory.py declares its outputs from the registry's entries
    from tsto_mdo.components.first_stage_trajectory import FirstStageTrajectoryComp
    config = load_case(ROOT / "cases" / "baseline.toml")
    prob = om.Problem()
    prob.model.add_subsystem("flight", FirstStageTrajectoryComp(**FirstStageTrajectoryComp.case_options(config)),
                             promotes=["*"])
    prob.setup()
    meta = {m["prom_name"]: m for m in prob.model.flight.get_io_metadata(("output",), ["units", "ref"]).values()}
    keys = registry.summary_keys("first_stage_trajectory")
    assert set(meta) == {names.variable(k) for k in keys}
    for key in keys:
        q, m = registry.lookup(key), meta[names.variable(key)]
        assert q.ref is not None, key
        assert m["ref"] == pytest.approx(om.convert_units(q.ref, q.units, m["units"]), rel=1e-12), key
    assert meta["staging:flight_path_angle"]["ref"] == pytest.approx(1.0)  # 1 rad, the flight's units
