"""`tsto close` (issue 12): the standard closure problem, closed and cannot-close results."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.cli import main
from tsto_mdo.drivers.close import binding_requirement, close, closure_config, closure_design_variables

CASES = Path(__file__).resolve().parents[1] / "cases"


def test_closure_variables_of_the_baseline():
    config = load_case(CASES / "baseline.toml")
    dvs = {d["name"]: (d["lower"], d["upper"]) for d in closure_design_variables(config)}
    assert dvs["trajectory.staging_flight_path_angle_deg"] == (60.0, 88.0)
    assert dvs["first_stage.propellant_mass_kg"] == pytest.approx((19500.0, 40500.0))
    assert dvs["upper_stage.propellant_mass_kg"] == pytest.approx((3900.0, 8100.0))
    # the baseline flies alpha steps (-35 deg for 170 s, 10 deg for 400 s): they are free too
    assert dvs["upper_stage.steering[0].aoa_deg"] == (-45.0, -10.0)
    assert dvs["upper_stage.steering[1].duration_s"] == pytest.approx((200.0, 600.0))
    problem = closure_config(config)
    assert problem.optimize.objective == "upper_stage.propellant_mass_fraction"
    assert len(problem.optimize.design_variables) == len(dvs)


def test_own_optimize_block_is_kept():
    config = load_case(CASES / "optimize_baseline.toml")
    assert closure_config(config).optimize.design_variables == config.optimize.design_variables


def test_binding_requirement_is_the_smallest_margin():
    rows = [{"name": "downrange", "margin": 5.0, "limit": 0.0},
            {"name": "propellant", "margin": -120.0, "limit": 0.0}]
    assert binding_requirement({"constraints": rows}) == ("propellant", -120.0)


def test_a_design_that_cannot_close_says_so(tmp_path):
    """A 50 kW/m2 heat-flux limit cannot be met by the baseline's re-entry (about 740 kW/m2
    at the nose): exit 0, status 'cannot close', the limit binding with a negative margin."""
    case = tmp_path / "cool.toml"
    case.write_text(f'extends = "{(CASES / "baseline.toml").as_posix()}"\n'
                    '[case]\nname = "cool_reentry"\n[limits]\nmax_heat_flux_kW_m2 = 50\n'
                    '[optimize]\nmax_iterations = 3\n')
    code = main(["close", str(case), "--out", str(tmp_path / "out")])
    assert code == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    closure = summary["closure"]
    assert closure["status"] == "cannot close"
    assert closure["binding_requirement"].startswith("peak_heat_flux_kW_m2")
    assert closure["binding_margin"] < -300.0  # kW/m2 over the limit
    assert (tmp_path / "out" / "optimum.toml").is_file()


@pytest.mark.parametrize("guidance", [pytest.param(None, marks=pytest.mark.slow), "optimal"])
def test_close_baseline(tmp_path, guidance):
    """Closed baseline: on the runway within 10 m, in orbit, PMF below the unclosed baseline's
    (the case's own alpha steps: slow; the self-steering upper stage: three variables)."""
    config = load_case(CASES / "baseline.toml")
    from tsto_mdo.drivers.run_case import run_case
    unclosed = run_case(config, None, plots=False).summary["upper_stage"]["propellant_mass_fraction"]
    res = close(config, tmp_path, verbose=False, guidance=guidance)
    s = res.optimization.summary
    assert res.status == "closed"
    assert abs(s["return"]["downrange_at_landing_km"]) <= 0.010
    assert s["upper_stage"]["orbit"]["reached"] and s["upper_stage"]["propellant_remaining_kg"] >= 0.0
    assert res.propellant_mass_fraction < unclosed
    again = load_case(tmp_path / "optimum.toml")
    assert with_overrides(again, {}).upper_stage.propellant_mass_kg == pytest.approx(
        s["upper_stage"]["propellant_mass_kg"], rel=1e-9)
