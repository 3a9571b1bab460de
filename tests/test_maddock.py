"""Trajectory validation case of thesis section 3.3 (cases/maddock_validation.toml): the
air-launched TSTO of Maddock, Toso, Ricciardi et al. with the X-34 planform.

Sourced figures (copied here; thesis Tables 3.1-3.2):
- Table 3.1, published column (Maddock et al.) and the thesis model's column;
- Table 3.2, the inputs (orbit, release state, staging angle, upper-stage alpha step).

NOT sourced: the published staging velocity and altitude. The thesis gives only the
relative differences of its own model (1.8 % velocity, 2.9 % altitude); the numbers are in
Figures 3.10-3.12, which the text extraction of the thesis does not contain, and the
Maddock et al. papers (AIAA 2017 "Vehicle and mission design of a future small payload
launcher"; Acta Astronautica 152, 2018) were only reachable as abstracts. So no test
compares the staging state with published values; the trajectory tests below check what
Table 3.2 prescribes (release state, staging angle, no turn, landing downrange, orbit).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tsto_mdo.case import load_case
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.drivers.run_case import run_case, run_vehicle
from tsto_mdo.reporting.tolerances import rel_tol
from tsto_mdo.trajectory.first_stage import simulate_first_stage

CASE = Path(__file__).resolve().parents[1] / "cases" / "maddock_validation.toml"

# Table 3.1: (published, thesis model)
TABLE_3_1 = {
    "first_stage": dict(total_mass_kg=(70872.0, 70225.0), dry_mass_kg=(11343.0, 11960.0),
                        thrust_vac_kN=(1164.0, 1167.0), isp_vac_s=(330.0, 332.0)),
    "upper_stage": dict(total_mass_kg=(12996.0, 12395.0), dry_mass_kg=(1853.0, 1752.0),
                        thrust_vac_kN=(129.6, 129.8), isp_vac_s=(352.0, 354.0)),
}
# Table 3.2
TABLE_3_2 = dict(orbit_altitude_km=600.0, orbit_inclination_deg=88.2, launch_altitude_km=11.0,
                 launch_latitude_deg=58.8, launch_velocity_m_s=250.0,
                 staging_flight_path_angle_deg=27.0, upper_stage_aoa_deg=18.0,
                 upper_stage_aoa_duration_s=200.0)
PAYLOAD_KG = 500.0  # Maddock et al., abstract: 500 kg to LEO

# Tolerances (stated, not fitted; the reproduction report uses the same table): engines are
# sized to Table 3.1 -> 1 %; total masses 5 %; dry masses 10 %, about twice the thesis
# model's own deviation (+5.4 % / -5.5 %).
_REPORT_KEY = {"thrust_vac_kN": "thrust_kN", "isp_vac_s": "isp_s"}  # summary key -> thesis key


def tol(stage: str, key: str) -> float:
    return rel_tol(f"{stage}.{_REPORT_KEY.get(key, key)}", "Table 3.1")

UPPER_STAGE_DRY_MISS = (
    "known miss: the Roskam/Table 2.1 relations of this mass model give the Maddock upper "
    "stage a dry mass of ~0.7 t, against 1853 kg published (thesis model 1752 kg); the tank "
    "masses do not depend on tank pressure here, so no documented input closes the gap")


@pytest.fixture(scope="module")
def config():
    return load_case(CASE)


@pytest.fixture(scope="module")
def vehicle(config):
    return run_vehicle(config).summary


def test_case_carries_the_table_3_2_inputs(config):
    m, t = config.mission, config.trajectory
    assert m.orbit_altitude_km == TABLE_3_2["orbit_altitude_km"]
    assert m.orbit_inclination_deg == TABLE_3_2["orbit_inclination_deg"]
    assert m.launch_site.latitude_deg == TABLE_3_2["launch_latitude_deg"]
    assert m.payload_mass_kg == PAYLOAD_KG
    assert t.air_launch.enabled and not t.reverse_takeoff.enabled
    assert t.air_launch.altitude_km == TABLE_3_2["launch_altitude_km"]
    assert t.air_launch.velocity_m_s == TABLE_3_2["launch_velocity_m_s"]
    assert t.staging_flight_path_angle_deg == TABLE_3_2["staging_flight_path_angle_deg"]
    steps = config.upper_stage.steering
    assert [(s.aoa_deg, s.duration_s) for s in steps] == [
        (TABLE_3_2["upper_stage_aoa_deg"], TABLE_3_2["upper_stage_aoa_duration_s"])]
    # propellant from the published column: total - dry - upper stage / - payload
    fs, us = TABLE_3_1["first_stage"], TABLE_3_1["upper_stage"]
    assert config.first_stage.propellant_mass_kg == pytest.approx(
        fs["total_mass_kg"][0] - fs["dry_mass_kg"][0] - us["total_mass_kg"][0])
    assert config.upper_stage.propellant_mass_kg == pytest.approx(
        us["total_mass_kg"][0] - us["dry_mass_kg"][0] - PAYLOAD_KG)


@pytest.mark.parametrize("stage", ["first_stage", "upper_stage"])
@pytest.mark.parametrize("key", ["thrust_vac_kN", "isp_vac_s"])
def test_engines_reproduce_table_3_1(vehicle, stage, key):
    assert vehicle[stage][key] == pytest.approx(TABLE_3_1[stage][key][0], rel=tol(stage, key))


def test_first_stage_masses_reproduce_table_3_1(vehicle):
    fs = vehicle["first_stage"]
    assert fs["total_mass_kg"] == pytest.approx(TABLE_3_1["first_stage"]["total_mass_kg"][0],
                                                rel=tol("first_stage", "total_mass_kg"))
    assert fs["dry_mass_kg"] == pytest.approx(TABLE_3_1["first_stage"]["dry_mass_kg"][0],
                                              rel=tol("first_stage", "dry_mass_kg"))


@pytest.mark.xfail(strict=True, reason=UPPER_STAGE_DRY_MISS)
def test_upper_stage_masses_reproduce_table_3_1(vehicle):
    us = vehicle["upper_stage"]
    assert us["dry_mass_kg"] == pytest.approx(TABLE_3_1["upper_stage"]["dry_mass_kg"][0],
                                              rel=tol("upper_stage", "dry_mass_kg"))
    assert us["total_mass_kg"] == pytest.approx(TABLE_3_1["upper_stage"]["total_mass_kg"][0],
                                                rel=tol("upper_stage", "total_mass_kg"))


def test_mass_bookkeeping_as_table_3_1(vehicle):
    """First-stage total = its dry + propellant + the whole upper stage (Table 3.1 / 4.1)."""
    fs, us = vehicle["first_stage"], vehicle["upper_stage"]
    assert fs["total_mass_kg"] == pytest.approx(
        fs["dry_mass_kg"] + fs["propellant_mass_kg"] + us["total_mass_kg"], rel=1e-6)
    assert us["total_mass_kg"] == pytest.approx(
        us["dry_mass_kg"] + us["propellant_mass_kg"] + PAYLOAD_KG, rel=1e-6)


def test_air_launch_flight_of_table_3_2(config):
    res = simulate_first_stage(first_stage_inputs_from_case(config))
    h = res.history
    assert h.altitude[0] == pytest.approx(TABLE_3_2["launch_altitude_km"] * 1e3)
    assert h.velocity[0] == pytest.approx(TABLE_3_2["launch_velocity_m_s"])
    assert not {"takeoff_run", "takeoff_climb", "turn"} & set(h.segment)
    assert math.degrees(res.staging.flight_path_angle) == pytest.approx(
        TABLE_3_2["staging_flight_path_angle_deg"], abs=0.05)
    r = res.ret
    assert r["returns_to_runway"] is False
    assert r["downrange_at_landing_km"] > r["reentry_downrange_km"] > res.staging.downrange / 1e3 > 0


def test_mission_reaches_the_table_3_2_orbit_plane():
    res = run_case(CASE, plots=False)
    assert res.error is None, res.error
    orbit = res.summary["upper_stage"]["orbit"]
    assert orbit["inclination_deg"] == pytest.approx(TABLE_3_2["orbit_inclination_deg"], abs=0.05)
    assert orbit["apogee_altitude_km"] == pytest.approx(TABLE_3_2["orbit_altitude_km"], abs=5.0)
    assert np.isfinite(res.summary["upper_stage"]["propellant_remaining_kg"])
