"""Mission group, run driver, size-to-orbit, dive-pressure coupling, optimizer."""
import json
import math
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest

from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.cli import main as cli_main
from tsto_mdo.drivers.optimize import BackoffScipyOptimizeDriver, optimize
from tsto_mdo.drivers.run_case import run_case
from tsto_mdo.groups.mission import build_mission_problem

CASES = Path(__file__).resolve().parents[1] / "cases"

from contract import CONTRACT_2, DV_FIRST as FS_DV, DV_UPPER as US_DV, ORBIT  # noqa: E402
from partials import central_difference  # noqa: E402


@pytest.fixture(scope="module")
def baseline_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("baseline")
    return run_case(CASES / "baseline.toml", out), out


def _finite(value):
    return isinstance(value, bool) or (isinstance(value, (int, float)) and math.isfinite(value))


def test_summary_json_has_every_contract_2_key_finite(baseline_run):
    result, out = baseline_run
    s = json.loads((out / "summary.json").read_text())
    assert s["case"] == "baseline" and "error" not in s
    for section, keys in CONTRACT_2.items():
        for k in keys:
            assert k in s[section], f"{section}.{k} missing"
            v = s[section][k]
            if isinstance(v, dict):
                assert v and all(_finite(x) for x in v.values()), f"{section}.{k} has non-finite entries"
            else:
                assert _finite(v), f"{section}.{k} = {v!r}"
    assert set(FS_DV) <= set(s["first_stage"]["delta_v_m_s"])
    assert set(US_DV) <= set(s["upper_stage"]["delta_v_m_s"])
    assert set(ORBIT) <= set(s["upper_stage"]["orbit"])
    assert isinstance(s["upper_stage"]["orbit"]["reached"], bool)
    assert isinstance(s["return"]["returns_to_runway"], bool)
    assert all(_finite(v) and v >= 0 for v in s["timing_s"].values())
    assert 0.0 < s["upper_stage"]["propellant_mass_fraction"] < 1.0  # a fraction, not percent
    # Table 2.1: 15 first-stage rows, 11 upper-stage rows
    assert len(s["first_stage"]["mass_breakdown_kg"]) == 15
    assert len(s["upper_stage"]["mass_breakdown_kg"]) == 11


def test_outputs_written(baseline_run):
    _result, out = baseline_run
    for name in ("first_stage_altitude_time.png", "first_stage_velocity_time.png",
                 "first_stage_altitude_downrange.png", "first_stage_delta_v.png",
                 "upper_stage_alpha.png", "upper_stage_delta_v.png", "both_stages.png", "aero_polars.png"):
        assert (out / name).stat().st_size > 10_000, name
    cr = om.CaseReader(str(out / "cases.sql"))
    case = cr.get_case(cr.list_cases("problem", out_stream=None)[-1])
    assert case.get_val("vehicle:takeoff_mass", units="kg")[0] == pytest.approx(
        json.loads((out / "summary.json").read_text())["first_stage"]["total_mass_kg"], rel=1e-12)


def test_mass_consistency(baseline_run):
    s = baseline_run[0].summary
    fs, us = s["first_stage"], s["upper_stage"]
    assert fs["total_mass_kg"] == pytest.approx(fs["dry_mass_kg"] + fs["propellant_mass_kg"] + us["total_mass_kg"],
                                                rel=1e-6)
    assert us["total_mass_kg"] == pytest.approx(us["dry_mass_kg"] + us["propellant_mass_kg"] + us["payload_mass_kg"],
                                                rel=1e-9)
    assert us["propellant_mass_fraction"] == pytest.approx(us["propellant_mass_kg"] / us["total_mass_kg"], rel=1e-9)
    assert sum(fs["mass_breakdown_kg"].values()) == pytest.approx(fs["dry_mass_kg"], rel=1e-9)
    # the staging state handed to the upper stage is the first stage's
    assert s["staging"]["flight_path_angle_deg"] == pytest.approx(79.0, abs=0.05)


def test_delta_v_identities_in_summary(baseline_run):
    s = baseline_run[0].summary
    b = s["first_stage"]["delta_v_m_s"]
    losses = sum(v for k, v in b.items() if k not in ("flight_velocity", "total"))
    assert b["total"] == pytest.approx(b["flight_velocity"] + losses, rel=5e-3)
    u = s["upper_stage"]["delta_v_m_s"]
    assert u["total"] == pytest.approx(u["flight_velocity"] + u["gravity_loss"] + u["steering_loss"], rel=1e-3)


def test_size_to_orbit_leaves_no_propellant():
    c = with_overrides(load_case(CASES / "baseline.toml"), {"solver.size_to_orbit": True})
    prob = build_mission_problem(c)
    prob.run_model()
    remaining = prob.get_val("upper_stage:propellant_remaining", units="kg")[0]
    assert abs(remaining) < 1.0
    m_p = prob.get_val("upper_stage:propellant_mass", units="kg")[0]
    assert 3000.0 < m_p < 9000.0 and m_p != pytest.approx(c.upper_stage.propellant_mass_kg, abs=1.0)
    assert prob.model.nonlinear_solver._iter_count <= 10  # Newton, not a crawl
    # consistency: the vehicle model sized with that propellant
    us_total = prob.get_val("upper_stage:total_mass", units="kg")[0]
    assert us_total == pytest.approx(m_p + prob.get_val("upper_stage:dry_mass", units="kg")[0] + 250.0, rel=1e-9)


def test_dive_pressure_coupled_to_trajectory():
    c = with_overrides(load_case(CASES / "baseline.toml"), {"solver.couple_dive_pressure": True})
    prob = build_mission_problem(c)
    prob.run_model()
    q_l = prob.get_val("first_stage:structure:dive_dynamic_pressure", units="kPa")[0]
    q_max = prob.model.first_stage_flight.first_stage_trajectory.last_run.ret["max_dynamic_pressure_kPa"]
    assert q_l == pytest.approx(q_max, rel=1e-4)
    # a larger q_L than the uncoupled 22.3 kPa makes the fuselage heavier (Eq. 2.30)
    assert q_l > 22.3
    base = build_mission_problem(load_case(CASES / "baseline.toml"))
    base.run_model()
    assert prob.get_val("first_stage:mass_breakdown:fuselage")[0] > base.get_val("first_stage:mass_breakdown:fuselage")[0]


def test_cli_exit_codes(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "%s"\n[upper_stage]\npropelant_mass_kg = 1\n' % (CASES / "baseline.toml").as_posix())
    assert cli_main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "did you mean 'upper_stage.propellant_mass_kg'" in capsys.readouterr().err
    # a mission that cannot be flown: 1500 kg of first-stage propellant never reaches staging
    fail = tmp_path / "fail.toml"
    fail.write_text('extends = "%s"\n[case]\nname = "fail"\n[first_stage]\npropellant_mass_kg = 1500\n'
                    % (CASES / "baseline.toml").as_posix())
    out = tmp_path / "f"
    assert cli_main(["run", str(fail), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "burn-out before the staging" in err
    s = json.loads((out / "summary.json").read_text())
    assert "burn-out before the staging" in s["error"]
    assert s["first_stage"]["dry_mass_kg"] > 0  # what was computed before the failure is kept


def test_n2_written(tmp_path):
    assert cli_main(["n2", str(CASES / "baseline.toml"), "--out", str(tmp_path)]) == 0
    html = (tmp_path / "n2.html").read_text()
    assert "OpenMDAO Model Hierarchy and N2 diagram" in html
    assert len(html) > 100_000  # the model data is embedded (compressed) in the page


class _Cliff(om.ExplicitComponent):
    """f = (x - 3)^2, undefined (AnalysisError) for x > 3.5."""

    def setup(self):
        self.add_input("x", 0.0)
        self.add_output("f", 0.0)
        self.declare_partials("f", "x")

    def compute(self, inputs, outputs):
        if inputs["x"][0] > 3.5:
            raise om.AnalysisError("beyond the cliff")
        outputs["f"] = (inputs["x"][0] - 3.0) ** 2

    def compute_partials(self, inputs, partials):
        partials["f", "x"] = 2.0 * (inputs["x"][0] - 3.0)


def test_backoff_driver_survives_analysis_errors():
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", _Cliff(), promotes=["*"])
    prob.model.add_design_var("x", lower=0.0, upper=10.0)
    prob.model.add_objective("f")
    prob.driver = BackoffScipyOptimizeDriver(optimizer="SLSQP", maxiter=50, tol=1e-8, disp=False)
    prob.setup()
    prob.set_val("x", 0.0)
    prob.run_driver()  # the first SLSQP step overshoots past x = 3.5
    assert prob.driver.failures and "beyond the cliff" in prob.driver.failures[0]
    assert prob.get_val("x")[0] == pytest.approx(3.0, abs=1e-3)


@pytest.mark.slow  # ~70 s: a whole optimisation (test_optimize.py covers the drivers fast)
def test_optimizer_beats_the_baseline(tmp_path):
    base = run_case(CASES / "baseline.toml").summary["upper_stage"]["propellant_mass_fraction"]
    res = optimize(CASES / "optimize_baseline.toml", tmp_path, verbose=False)
    s = res.summary
    assert res.success, res.report
    assert s["return"]["downrange_at_landing_km"] <= 1e-2  # back on the runway (10 m tolerance)
    assert s["upper_stage"]["propellant_remaining_kg"] >= -1e-2 and s["upper_stage"]["orbit"]["apogee_altitude_km"] \
        == pytest.approx(600.0, abs=5.0) and s["upper_stage"]["orbit"]["perigee_altitude_km"] == pytest.approx(600.0, abs=5.0)
    assert s["upper_stage"]["propellant_mass_fraction"] < base - 1e-3
    # the optimum is written as a case file that reproduces it through the ordinary path
    again = run_case(load_case(res.optimum_case)).summary
    assert again["upper_stage"]["propellant_mass_fraction"] == pytest.approx(
        s["upper_stage"]["propellant_mass_fraction"], rel=1e-12)
    assert (tmp_path / "convergence.png").stat().st_size > 10_000
    hist = (tmp_path / "optimization_history.csv").read_text().splitlines()
    assert len(hist) == res.evaluations + 1
    assert np.isfinite(res.wall_time) and res.wall_time > 0.0  # speed: benchmarks/, not here


def test_optimize_case_errors(tmp_path, capsys):
    base = (CASES / "optimize_baseline.toml").as_posix()
    bad = tmp_path / "bad_dv.toml"
    bad.write_text(f'extends = "{base}"\n[[optimize.design_variables]]\nname = "wing_span"\nlower = 1\nupper = 2\n')
    assert cli_main(["optimize", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    # design variables are case keys; the error names the nearest one and lists them all
    assert "'wing_span' is not a key path" in err and "first_stage.wing.panels[0].span_m" in err
    # optimizers that are not installed: tests/test_optimize.py


def test_steering_end_angle_through_the_mission_and_as_design_variable(tmp_path, capsys):
    """upper_stage.steering[i].end_flight_path_angle_deg reaches the upper-stage component
    and is an optimizer design variable only where the case gives it a value. The baseline's
    fixed pitch-over (-35 deg for 170 s, tuned on the old model's faster staging) ends
    descending from this model's staging and its coast dips below the 80 km floor: reported
    as a negative margin, orbit not reached, both constraint rows FAIL. Ending the step at
    29.3 deg (its inertial attitude at 170 s on that old, orbit-reaching baseline) flies:
    orbit reached, the coast above the floor (measured: +111 km, 23.0 kg left)."""
    base = load_case(CASES / "baseline.toml")
    low = run_case(base, plots=False).summary
    assert "error" not in low
    assert not low["upper_stage"]["orbit"]["reached"]
    assert low["upper_stage"]["coast_floor_margin_km"] < 0.0
    failed = {r["name"] for r in low["constraints"] if not r["passed"]}
    assert {"upper-stage coast-floor margin [km] >= 0", "upper-stage propellant remaining [kg] >= 0"} <= failed
    ended = run_case(with_overrides(base, {"upper_stage.steering[0].end_flight_path_angle_deg": 29.3}),
                     plots=False).summary
    assert "error" not in ended
    assert ended["upper_stage"]["orbit"]["reached"]
    assert ended["upper_stage"]["coast_floor_margin_km"] > 0.0
    assert ended["upper_stage"]["propellant_remaining_kg"] >= 0.0
    assert all(r["passed"] for r in ended["constraints"] if r["name"].startswith("upper-stage"))
    # the design variable needs a starting value in the case
    opt = (CASES / "optimize_baseline.toml").as_posix()
    bad = tmp_path / "bad_end.toml"
    bad.write_text(f'extends = "{opt}"\n[[optimize.design_variables]]\n'
                   'name = "upper_stage.steering[0].end_flight_path_angle_deg"\nlower = 20\nupper = 40\n')
    assert cli_main(["optimize", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "has no end_flight_path_angle_deg" in capsys.readouterr().err
    beyond = tmp_path / "beyond.toml"
    beyond.write_text(f'extends = "{opt}"\n[[optimize.design_variables]]\n'
                      'name = "upper_stage.steering[5].aoa_deg"\nlower = -20\nupper = 0\n')
    assert cli_main(["optimize", str(beyond), "--out", str(tmp_path / "o2")]) == 2
    assert "the case has only 2 upper_stage.steering entries" in capsys.readouterr().err


def test_design_variable_bounds_must_be_allowed_case_values(tmp_path, capsys):
    opt = (CASES / "optimize_baseline.toml").as_posix()
    bad = tmp_path / "wide.toml"
    bad.write_text(f'extends = "{opt}"\n[[optimize.design_variables]]\n'
                   'name = "trajectory.staging_flight_path_angle_deg"\nlower = 60\nupper = 95\n')
    assert cli_main(["optimize", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bound 95" in err and "staging_flight_path_angle_deg" in err and "90" in err


def test_override_of_a_missing_list_entry_names_the_key():
    from tsto_mdo.case import CaseError
    base = load_case(CASES / "baseline.toml")
    with pytest.raises(CaseError, match=r"upper_stage.steering\[5\].aoa_deg: index \[5\] out of range, "
                       r"the case has 2 entries in upper_stage.steering"):
        with_overrides(base, {"upper_stage.steering[5].aoa_deg": -10.0})


# ------------------------------------------------------------------ derivatives and purity
GUIDED = {"upper_stage.guidance": "optimal", "upper_stage.steering": []}
TOTALS_OF = ("upper_stage:propellant_mass_fraction", "return:downrange_at_landing",
             "upper_stage:propellant_remaining")
# design variable of cases/optimize_baseline_guided.toml -> the two steps of the reference
# central difference of the whole model (in the model's units: deg, kg)
TOTALS_WRT = {"trajectory:staging_flight_path_angle": (0.1, 0.025),
              "first_stage:propellant_mass": (80.0, 20.0), "upper_stage:propellant_mass": (40.0, 10.0)}


@pytest.mark.slow  # a linearisation and 18 runs of the whole mission (12 differenced, 6 back)
def test_model_totals_match_central_differences_of_the_whole_model():
    """prob.compute_totals, assembled by OpenMDAO from the partials (the vehicle's analytic
    or complex step, the upper stage's exact sensitivities, the first-stage block's
    FIRST_STAGE_APPROX), against central differences of the whole model at two steps.
    Measured: the two steps agree to <= 2.7e-3; the totals within 3.6e-3 of the wider one
    (the first-stage flight's noise limits both sides; 1.5e-3 with a central
    FIRST_STAGE_APPROX); the propellant mass fraction, analytic, within 2e-5 (the wide
    step's truncation). The upper stage is linearised once and never evaluated for it."""
    prob = build_mission_problem(with_overrides(load_case(CASES / "baseline.toml"), GUIDED))
    prob.run_model()
    log = prob.model.discipline_log
    before = dict(log.evaluations)
    tot = prob.compute_totals(of=list(TOTALS_OF), wrt=list(TOTALS_WRT))
    assert log.evaluations["upper_stage_trajectory"] == before["upper_stage_trajectory"]  # not differenced
    assert log.linearizations["upper_stage_trajectory"] == 1
    assert log.evaluations["first_stage_trajectory"] > before["first_stage_trajectory"]  # the FD block
    for wrt, (h_wide, h) in TOTALS_WRT.items():
        wide, fine = central_difference(prob, wrt, TOTALS_OF, h_wide), central_difference(prob, wrt, TOTALS_OF, h)
        for k, of in enumerate(TOTALS_OF):
            exact = tot[of, wrt][0, 0]
            if of == TOTALS_OF[0] and wrt != "upper_stage:propellant_mass":
                assert exact == 0.0 and wide[k] == 0.0  # the upper stage's own masses only
                continue
            # the mass fraction's wide difference carries (h / m)^2 ~ 4e-5 of truncation
            rel = 1e-4 if of == TOTALS_OF[0] else 5e-3
            assert wide[k] == pytest.approx(fine[k], rel=rel), (of, wrt, "difference not converged")
            assert exact == pytest.approx(wide[k], rel=rel), (of, wrt)


def _all_outputs(prob):
    return {k: np.array(v["val"], dtype=float).copy()
            for k, v in prob.model.list_outputs(out_stream=None, prom_name=True, return_format="dict").items()}


@pytest.mark.slow  # ~40 s: four runs of the mission, two of them with a cold steering solve
def test_mission_result_does_not_depend_on_the_order_of_evaluation():
    """Designs A (staging angle 78.5 deg) and B (6100 kg upper-stage propellant) evaluated A
    then B and B then A, each order in its own problem (so the second run of each starts
    from the first's state: warm steering solve, aero cache, mass loop): every output the
    same to 1e-9 relative, the coast-floor margin (~0 on the floor) to 1e-9 of the floor
    altitude. Measured: <= 3e-11 relative (the steering law and the losses), the margin
    <= 1e-7 m, every other discipline's outputs bit-identical."""
    config = with_overrides(load_case(CASES / "baseline.toml"), GUIDED)
    base = {"trajectory:staging_flight_path_angle": 79.0, "upper_stage:propellant_mass": 6000.0}
    designs = {"a": {**base, "trajectory:staging_flight_path_angle": 78.5},
               "b": {**base, "upper_stage:propellant_mass": 6100.0}}
    runs = {}
    for order in ("ab", "ba"):
        prob = build_mission_problem(config)
        for d in order:
            for k, v in designs[d].items():
                prob.set_val(k, v)
            prob.run_model()
            runs[order, d] = _all_outputs(prob)
    for d in "ab":
        for k, v in runs["ab", d].items():
            w = runs["ba", d][k]
            if k.endswith("coast_floor_margin"):
                np.testing.assert_allclose(w, v, rtol=0.0, atol=1e-9 * 80e3, err_msg=k)
            else:
                np.testing.assert_allclose(w, v, rtol=1e-9, atol=0.0, err_msg=k)


def test_no_method_of_an_instance_is_replaced():
    """Timing, completion and failures of the disciplines come from their classes (the
    mixins of components/discipline.py), not from methods replaced on instances."""
    package = Path(__file__).resolve().parents[1] / "tsto_mdo"
    found = [f"{p.relative_to(package)}:{n}" for p in package.rglob("*.py")
             for n, line in enumerate(p.read_text().splitlines(), 1)
             if any(s in line for s in ("compute =", "_solve_nonlinear =", "setattr("))]
    assert not found, found
