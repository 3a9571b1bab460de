"""Every case file of cases/ through the whole mission (``run_case``), and the qualitative
results of the thesis studies (chapters 4.3.2 and 5). Thesis figures copied here.

The baseline's calibration moves (steering, engines, aero), so these tests assert the
thesis's directions and sourced magnitudes, never today's numbers.
"""
from __future__ import annotations

import math
from pathlib import Path

import openmdao.api as om
import pytest

from tsto_mdo.drivers.run_case import run_case
from tsto_mdo.reporting.tolerances import rel_tol

CASES = Path(__file__).resolve().parents[1] / "cases"
CASE_FILES = sorted(p.name for p in CASES.glob("*.toml"))

from contract import CONTRACT_2, DV_FIRST, DV_UPPER, ORBIT  # noqa: E402
VEHICLE_SECTIONS = ("first_stage", "upper_stage")  # computed before any trajectory can fail

REVERSE_AERO_LOSS_CHANGE = 1.22  # section 5.3 / 6.1: +122 %
PARALLEL_GLIDE_MISS = ("known miss: glide 151 vs 176 km: Hoerner subsonic base drag on the 62 % larger "
                       "base plus the stubby-body form factor drop the M 0.3 L/D from 8.68 to 6.66; the "
                       "thesis has no subsonic base drag (Fig. 2.9). The ~70 km staging comes from its "
                       "22 t / 76 deg inputs (the series layout with the same inputs: 76.6 km)")
# Table 4.6 elevation [m], Table 4.7 upper-stage flight velocity [m/s] (baseline 5860.9)
SPACEPORTS = {
    "spaceport_oamaru": (30.0, 5858.0),
    "spaceport_pukaki": (1575.0, 5823.0),
    "spaceport_rostock_laage": (42.0, 5857.3),
    "spaceport_colorado": (1680.0, 5821.1),
    "spaceport_midland": (875.0, 5841.7),
}

_RUNS: dict = {}


def run(name: str):
    """One mission run per case file per test session (a run is ~0.3 s warm)."""
    if name not in _RUNS:
        _RUNS[name] = run_case(CASES / name, plots=False)
    return _RUNS[name]


def ok(name: str) -> dict:
    res = run(name + ".toml")
    assert res.error is None, f"{name}: {res.error}"
    return res.summary


def _finite_tree(obj, path):
    if isinstance(obj, bool):
        return
    if isinstance(obj, dict):
        for k, v in obj.items():
            _finite_tree(v, f"{path}.{k}")
        return
    assert isinstance(obj, (int, float)), f"{path} = {obj!r} is not a number"
    assert math.isfinite(obj), f"{path} = {obj} is not finite"


# ----------------------------------------------------------------------------- every case
@pytest.mark.parametrize("name", CASE_FILES)
def test_case_runs_with_finite_contract_2_or_a_recorded_analysis_error(name):
    res = run(name)
    s = res.summary
    assert isinstance(s.get("case"), str) and s["case"]
    sections = VEHICLE_SECTIONS if res.error else tuple(CONTRACT_2)
    for section in sections:
        for key in CONTRACT_2[section]:
            if res.error and key in ("delta_v_m_s", "orbit", "propellant_remaining_kg"):
                continue  # trajectory outputs: not computed when the flight failed
            assert key in s[section], f"{name}: {section}.{key} missing"
            _finite_tree(s[section][key], f"{section}.{key}")
    if res.error is None:
        assert set(DV_FIRST) <= set(s["first_stage"]["delta_v_m_s"])
        assert set(DV_UPPER) <= set(s["upper_stage"]["delta_v_m_s"])
        assert set(ORBIT) <= set(s["upper_stage"]["orbit"])
        assert isinstance(s["upper_stage"]["orbit"]["reached"], bool)
        assert isinstance(s["return"]["returns_to_runway"], bool)
        assert "error" not in s or not s["error"]
        return
    # a failure must be recorded with its reason, and be an analysis failure (not a set-up
    # error): running the same model again raises AnalysisError
    assert s.get("error") == res.error and len(res.error) > 20
    with pytest.raises(om.AnalysisError):
        res.problem.run_model()


# ----------------------------------------------------------------------------- case studies
@pytest.mark.parametrize("study", [
    "alternative_wing",
    pytest.param("parallel_fuselage", marks=pytest.mark.xfail(strict=True, reason=PARALLEL_GLIDE_MISS)),
])
def test_case_study_glides_further_than_the_baseline(study):
    """Chapter 5: 170 km baseline -> 225 km (alternative wing), 210 km (parallel fuselage)."""
    base = ok("baseline")["return"]["effective_gliding_range_km"]
    assert ok(study)["return"]["effective_gliding_range_km"] > base


def test_boostback_4pct_glides_further_than_2pct_and_baseline():
    """Section 5.4: 2 % gives ~40 km extra gliding range, 4 % raises it to 250 km."""
    base = ok("baseline")["return"]["effective_gliding_range_km"]
    two = ok("boostback_2pct")["return"]["effective_gliding_range_km"]
    four = ok("boostback_4pct")["return"]["effective_gliding_range_km"]
    assert base < two < four


def test_reverse_takeoff_raises_the_first_stage_aerodynamic_loss():
    """Section 5.3/6.1: +122 % aerodynamic loss; checked for sign and to within half of it."""
    base = ok("baseline")["first_stage"]["delta_v_m_s"]["aerodynamic_loss"]
    rto = ok("reverse_takeoff")["first_stage"]["delta_v_m_s"]["aerodynamic_loss"]
    change = rto / base - 1.0
    assert change > 0.0
    assert change == pytest.approx(REVERSE_AERO_LOSS_CHANGE,
                                   rel=rel_tol("first_stage_aerodynamic_loss_change_pct"))
    # and it stages with negative downrange ("a negative downrange after ascent")
    assert ok("reverse_takeoff")["staging"]["downrange_km"] < 0.0


# ----------------------------------------------------------------------------- spaceports
@pytest.mark.parametrize("name", sorted(SPACEPORTS))
def test_spaceport_case_is_the_baseline_at_the_table_4_6_site(name):
    s, b = ok(name), ok("baseline")
    for key in ("propellant_mass_kg", "wing_area_m2", "thrust_vac_kN"):
        assert s["first_stage"][key] == pytest.approx(b["first_stage"][key], rel=1e-9)
    assert s["return"]["takeoff_ground_run_m"] > 0.0


@pytest.mark.parametrize("name", ["spaceport_pukaki", "spaceport_colorado", "spaceport_midland"])
def test_elevated_spaceports_follow_table_4_7(name):
    """Section 4.3.2: an elevated runway lowers the first-stage aerodynamic loss, raises the
    staging velocity, so the upper stage delivers less flight velocity (Table 4.7: 5823.0 /
    5821.1 / 5841.7 vs 5860.9 m/s) with more gravity loss (2008.6 / 2001.0 / 2002.1 vs 1971.8)."""
    s, b = ok(name), ok("baseline")
    fs, fb = s["first_stage"]["delta_v_m_s"], b["first_stage"]["delta_v_m_s"]
    assert fs["aerodynamic_loss"] < fb["aerodynamic_loss"]
    assert s["staging"]["velocity_m_s"] > b["staging"]["velocity_m_s"]
    us, ub = s["upper_stage"]["delta_v_m_s"], b["upper_stage"]["delta_v_m_s"]
    assert us["flight_velocity"] < ub["flight_velocity"]
    assert us["gravity_loss"] > ub["gravity_loss"]
    # elevated sites do not make it fully back (section 4.3.2): landing further downrange
    assert s["return"]["downrange_at_landing_km"] > b["return"]["downrange_at_landing_km"]


def test_spaceport_flight_velocity_order_follows_elevation():
    """Table 4.7: baseline (0 m) > Midland (875 m) > Pukaki (1575 m), Colorado (1680 m)."""
    fv = {n: ok(n)["upper_stage"]["delta_v_m_s"]["flight_velocity"] for n in SPACEPORTS}
    base = ok("baseline")["upper_stage"]["delta_v_m_s"]["flight_velocity"]
    assert base > fv["spaceport_midland"] > max(fv["spaceport_pukaki"], fv["spaceport_colorado"])


def test_latitude_matters_less_than_elevation_for_polar_orbits():
    """Section 4.3.2: latitude has "very little effect" for polar orbits. The sea-level sites
    (Oamaru -45 deg, Rostock 53.9 deg) change the upper-stage flight velocity less than the
    elevated Pukaki and Colorado (thesis: -2.9 / -3.6 m/s vs -37.9 / -39.8 m/s)."""
    base = ok("baseline")["upper_stage"]["delta_v_m_s"]["flight_velocity"]
    d = {n: abs(ok(n)["upper_stage"]["delta_v_m_s"]["flight_velocity"] - base) for n in SPACEPORTS}
    assert max(d["spaceport_oamaru"], d["spaceport_rostock_laage"]) < \
        min(d["spaceport_pukaki"], d["spaceport_colorado"])
