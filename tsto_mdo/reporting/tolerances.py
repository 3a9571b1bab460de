"""The relative tolerances within which our numbers must match the thesis's: one table, read
by the tests that assert them and by the reproduction report that counts the rows within them.

Keys are the thesis keys of tsto_mdo/data/thesis_tables.toml (a budget term as
``<stage>_delta_v.<term>``), optionally qualified by the thesis table where a test holds that
table to another tolerance than the default. A quantity no test compares with the thesis has
no entry (the report then says "no test tolerance"); add one only together with the test.
"""
from __future__ import annotations

# key -> relative tolerance (|ours - reference| <= tol * |reference|)
REL_TOL: dict[str, float] = {
    # tests/test_first_stage.py: Table 4.2 baseline budget
    "first_stage_delta_v.flight_velocity": 0.05,
    "first_stage_delta_v.gravity_loss": 0.15,
    "first_stage_delta_v.aerodynamic_loss": 0.15,
    "first_stage_delta_v.pressure_loss": 0.15,
    # tests/test_first_stage.py: the return figures of the text (chapters 5-6)
    "effective_gliding_range_km": 0.25,
    "altitude_retained_after_reentry_km": 0.25,
    # tests/test_upper_stage.py: Table 4.5 baseline budget
    "upper_stage_delta_v.flight_velocity": 0.03,
    "upper_stage_delta_v.gravity_loss": 0.15,
    "upper_stage_delta_v.total": 0.03,
    # tests/test_vehicle.py: Table 4.1 masses
    "first_stage.dry_mass_kg": 0.05,
    "first_stage.total_mass_kg": 0.03,
    "upper_stage.dry_mass_kg": 0.15,
    # tests/test_geometry.py: Table 4.1 fuselage length
    "fuselage.length_m": 0.10,
    # tests/test_vehicle.py: Table 5.2, the parallel layout's dry mass and its change
    "Table 5.2:first_stage.dry_mass_kg": 0.10,
    "first_stage_dry_mass_change_pct": 0.10,
    # tests/test_cases_studies.py: section 5.3, +122 % aerodynamic loss "to within half of it"
    "first_stage_aerodynamic_loss_change_pct": 0.5,
    # tests/test_maddock.py: Table 3.1 against the PUBLISHED column (Maddock et al.): engines
    # are sized to it -> 1 %; total masses 5 %; dry masses 10 %, about twice the thesis
    # model's own deviation (+5.4 % / -5.5 %)
    "Table 3.1:first_stage.thrust_kN": 0.01,
    "Table 3.1:first_stage.isp_s": 0.01,
    "Table 3.1:upper_stage.thrust_kN": 0.01,
    "Table 3.1:upper_stage.isp_s": 0.01,
    "Table 3.1:first_stage.total_mass_kg": 0.05,
    "Table 3.1:upper_stage.total_mass_kg": 0.05,
    "Table 3.1:first_stage.dry_mass_kg": 0.10,
    "Table 3.1:upper_stage.dry_mass_kg": 0.10,
}
# tables whose tests compare with another reference than the report's "thesis" column
# (Table 3.1: the report shows the thesis model's column, the tests use the published one)
TOLERANCE_REFERENCE = {"Table 3.1": "published"}


def rel_tol(key: str, table: str | None = None) -> float | None:
    """The tests' relative tolerance of a thesis key (in ``table``), None if no test has one."""
    if table is not None and f"{table}:{key}" in REL_TOL:
        return REL_TOL[f"{table}:{key}"]
    return REL_TOL.get(key)
