"""The reproduction report's row classes (input / calibrated / predicted) and tolerances.

- every row of every thesis table matches exactly one rule of row_classes.RULES, and every
  rule is used;
- a row whose number equals a value of the case as run (an echo: propellant masses, payload,
  a staging angle that ends the ascent) is never counted as predicted -- found by comparing
  ours with every numeric value of the resolved case file, not from the rule table;
- spot checks of the classes, the tolerance the report takes from the tests' table, and the
  summary's count of predicted rows within it.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from tsto_mdo.case import to_dict
from tsto_mdo.data import thesis_tables
from tsto_mdo.reporting import comparison
from tsto_mdo.reporting.comparison import Row, build_tables, class_counts
from tsto_mdo.reporting.row_classes import (CALIBRATED, CLASSES, INPUT, PREDICTED, RULES, classify,
                                            matching_rules)
from tsto_mdo.reporting.tolerances import REL_TOL, rel_tol

ROOT = Path(__file__).resolve().parents[1]
THESIS = thesis_tables()


@pytest.fixture(scope="module")
def empty_tables():
    return build_tables(THESIS, lambda *a: math.nan, lambda *a: math.nan)


def _rows(tables):
    return [r for rows in tables.values() for r in rows]


def test_every_row_has_exactly_one_class_and_every_rule_is_used(empty_tables):
    rows = _rows(empty_tables)
    assert len(rows) == 197
    used = set()
    for r in rows:
        found = matching_rules(r.table, r.column, r.key)
        assert len(found) == 1, f"{r.table} / {r.column} / {r.key}: {len(found)} rules"
        assert found[0].cls in CLASSES
        used.add(id(found[0]))
        if found[0].cls == CALIBRATED:  # a calibration names the input it rests on
            assert found[0].inputs and found[0].why
    assert {id(rule) for rule in RULES} == used, "a rule that classes no row"
    with pytest.raises(ValueError, match="0 classification rules"):
        classify("Table 4.1", "baseline", "no.such_key")


def test_spot_classes(empty_tables):
    def row(table, column, key):
        return next(r for r in empty_tables[table] if r.column == column and r.key == key)

    dry = row("Table 4.1", "baseline", "first_stage.dry_mass_kg").rule
    assert dry.cls == CALIBRATED and dry.inputs == ("first_stage.structure.dive_dynamic_pressure_kPa",)
    # the same quantity of another case is the mass model's prediction
    assert row("Table 5.2", "parallel fuselage", "first_stage.dry_mass_kg").cls == PREDICTED
    assert row("Table 3.1", "Maddock validation", "first_stage.dry_mass_kg").cls == PREDICTED
    thrust = row("Table 3.1", "Maddock validation", "upper_stage.thrust_kN").rule
    assert thrust.cls == CALIBRATED and "upper_stage.engine.mass_flow_kg_s" in thrust.inputs
    assert row("Baseline figures in the text", "baseline", "first_stage_vacuum_thrust_kN_haex").cls == CALIBRATED
    pl = row("Table 4.2", "baseline", "first_stage_delta_v.pressure_loss").rule
    assert pl.cls == CALIBRATED and pl.inputs == ("first_stage.engine.chamber_pressure_MPa",)
    assert row("Table 4.2", "AR x1.25", "first_stage_delta_v.pressure_loss").cls == PREDICTED
    assert row("Table 4.2", "baseline", "first_stage_delta_v.aerodynamic_loss").cls == PREDICTED
    assert row("Table 4.5", "gamma 70", "upper_stage_delta_v.steering_loss").cls == PREDICTED
    angle = row("Table 5.4", "boostback 4%", "staging_flight_path_angle_deg").rule
    assert angle.cls == INPUT and angle.inputs == ("trajectory.staging_flight_path_angle_deg",)
    assert row("Table 5.1", "alternative wing", "upper_stage.payload_mass_kg").cls == INPUT
    # every key the report reads from the case file is an input naming that case key
    for key, (case_key, _scale) in comparison._INPUTS.items():
        rule = next(r.rule for r in _rows(empty_tables) if r.key == key)
        assert rule.cls == INPUT and rule.inputs == (case_key,), key


def test_tolerances_are_the_tests_table_and_name_report_rows(empty_tables):
    rows = _rows(empty_tables)
    for k in REL_TOL:
        table, _, key = k.rpartition(":")
        assert any(r.key == key and (not table or r.table == table) for r in rows), k
    # a table-qualified tolerance wins over the quantity's default
    assert rel_tol("first_stage.dry_mass_kg", "Table 4.1") == 0.05
    assert rel_tol("first_stage.dry_mass_kg", "Table 5.2") == 0.10
    assert rel_tol("first_stage.dry_mass_kg", "Table 3.1") == 0.10
    assert rel_tol("upper_stage_delta_v.steering_loss") is None  # no test holds it to the thesis


def test_within_tolerance_and_the_summary_counts_only_predicted_rows():
    # Table 3.1 is held to the published column (as tests/test_maddock.py): 10300 kg is -9.2 %
    # of the published 11343 (within 10 %) but -13.9 % of the thesis model's 11960
    mad = Row("Table 3.1", "Maddock validation", "first_stage.dry_mass_kg", 11960.0, 10300.0, published=11343.0)
    assert mad.within_tolerance is True and abs(mad.diff_pct) > 10.0
    par = Row("Table 5.2", "parallel fuselage", "first_stage.dry_mass_kg", 5234.0, 5800.0)  # +10.8 %
    base = Row("Table 4.1", "baseline", "first_stage.dry_mass_kg", 6998.0, 6982.0)  # calibrated
    steer = Row("Table 4.5", "baseline", "steering_loss", 318.4, 322.2, key="upper_stage_delta_v.steering_loss")
    gone = Row("Table 4.2", "AR x1.5", "gravity_loss", 1308.6, math.nan, key="first_stage_delta_v.gravity_loss")
    assert par.within_tolerance is False and steer.within_tolerance is None and gone.within_tolerance is None
    c = class_counts({"t": [mad, par, base, steer, gone]})
    assert c.total == 5 and c.by_class == {PREDICTED: 4, CALIBRATED: 1}
    assert (c.predicted_computed, c.predicted_with_tolerance, c.predicted_within) == (3, 2, 1)
    assert "4 predicted" in c.sentence() and "1 are within" in c.sentence()


# ----------------------------------------------------------------------------- echo rows
def _numbers(node):
    if isinstance(node, dict):
        for v in node.values():
            yield from _numbers(v)
    elif isinstance(node, list):
        for v in node:
            yield from _numbers(v)
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield float(node)


def _echoes(value: float, config) -> bool:
    """Ours equals a number of the case as run (as is, or m -> km)."""
    return any(math.isclose(value, v * s, rel_tol=1e-6, abs_tol=1e-9)
               for v in _numbers(to_dict(config)) for s in (1.0, 1e-3))


@pytest.fixture(scope="module")
def case_study_tables(tmp_path_factory):
    """The chapter-5 and Table 3.1 cases run (cases/studies/case_studies.toml, 7 cases):
    the tables whose rows can echo the case files."""
    from tsto_mdo.drivers.reproduce import case_as_run, make_lookups, run_studies
    results = run_studies(ROOT / "cases" / "studies", tmp_path_factory.mktemp("studies"),
                          only={"case_studies"}, progress=False)
    lookup, config_value = make_lookups(results)
    tables = build_tables(THESIS, lookup, config_value)
    configs = {label: case_as_run(results["case_studies"], label) for label in
               {r.label for r in _rows(tables) if r.study == "case_studies"}}
    return tables, configs


def test_echo_rows_are_never_predicted(case_study_tables):
    tables, configs = case_study_tables
    echoes = []
    for r in _rows(tables):
        if r.study != "case_studies" or not math.isfinite(r.ours):
            continue
        if _echoes(r.ours, configs[r.label]):
            echoes.append(r)
            assert r.cls != PREDICTED, f"{r.table} / {r.column} / {r.key}: ours {r.ours} is a case value"
    keys = {r.key for r in echoes}
    # the detector finds the known echoes: both propellant masses, the payload and the
    # staging angle of every chapter-5 case (Tables 4.1, 5.1-5.4: 6 columns)
    for key in ("first_stage.propellant_mass_kg", "upper_stage.propellant_mass_kg",
                "upper_stage.payload_mass_kg", "staging_flight_path_angle_deg"):
        assert sum(1 for r in echoes if r.key == key) == 6, key
    assert {"orbit_altitude_km", "wing.root_chord_m", "fuselage.diameter_m"} <= keys
    # and a predicted row is a model result: e.g. no first-stage dry mass equals a case value
    assert "first_stage.dry_mass_kg" not in keys
