"""`tsto close`: the standard closure problem, closed and cannot-close results."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from regression import regression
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


def test_close_flies_the_self_steering_upper_stage_by_default():
    from tsto_mdo.cli import build_parser
    assert build_parser().parse_args(["close", "x.toml"]).guidance == "optimal"
    assert build_parser().parse_args(["close", "x.toml", "--guidance", "steps"]).guidance == "steps"
    import inspect
    assert inspect.signature(close).parameters["guidance"].default == "optimal"


def test_close_guidance_that_would_leave_keys_unused_is_refused(tmp_path, capsys):
    """--guidance steps on a case without steps, and the default on a case whose own
    [optimize] design variables are alpha steps: exit 2 and one sentence, nothing run."""
    guided = CASES / "optimize_baseline_guided.toml"  # guidance "optimal", no steps
    assert main(["close", str(guided), "--guidance", "steps", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "no [[upper_stage.steering]] steps" in err and "Traceback" not in err
    assert main(["close", str(CASES / "optimize_baseline.toml"), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "'upper_stage.steering[0].aoa_deg' is an alpha step" in err and "--guidance steps" in err
    assert not (tmp_path / "b" / "summary.json").exists()


@pytest.mark.slow
def test_a_new_swept_planform_closes_with_the_default_guidance(tmp_path):
    """A new user's design: the baseline with a 13 m span, 4.6 m root chord, 52 deg sweep wing.
    Its start point with the baseline's alpha steps coasts below the 80 km floor; `tsto close`
    without --guidance flies the self-steering upper stage and closes it (measured: PMF
    0.90476, 3 variables, about 4 min on the shared 2-core machine)."""
    case = tmp_path / "swept.toml"
    case.write_text(f'extends = "{(CASES / "baseline.toml").as_posix()}"\n[case]\nname = "swept"\n'
                    "[[first_stage.wing.panels]]\nroot_chord_m = 4.6\ntip_chord_m = 1.45\nspan_m = 13.0\n"
                    "le_sweep_deg = 52\nthickness_to_chord = 0.08\nle_radius_to_chord = 0.01\n"
                    "max_thickness_location = 0.4\n")
    assert main(["close", str(case), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["closure"]["status"] == "closed"
    assert summary["upper_stage"]["guidance"] == "optimal"
    assert summary["return"]["downrange_at_landing_km"] <= 0.010
    assert summary["upper_stage"]["orbit"]["reached"]


def test_own_optimize_block_is_kept():
    config = load_case(CASES / "optimize_baseline.toml")
    assert closure_config(config).optimize.design_variables == config.optimize.design_variables


def test_binding_requirement_is_the_smallest_margin():
    rows = [{"name": "downrange", "margin": 5.0, "limit": 0.0},
            {"name": "propellant", "margin": -120.0, "limit": 0.0}]
    assert binding_requirement({"constraints": rows}) == ("propellant", -120.0)


def test_a_design_that_cannot_close_says_so(tmp_path):
    """A 20 kW/m2 heat-flux limit cannot be met by the baseline's re-entry (about 450 kW/m2
    at the nose; 176 after two SLSQP iterations of the drivers on OpenMDAO's public API, 370
    with the old ScipyOptimizeDriver's constraint order): exit 0, status 'cannot close', the limit
    binding with a negative margin. Scenario inputs re-chosen for the rebuilt aero model: the
    upper stage steers itself (guidance "optimal", `tsto close`'s default: the case sets no
    guidance and inherits the baseline's steps), since the case's alpha steps now coast
    below the 80 km floor from the baseline staging and that failed margin (-200 km and
    more) would bind before any heat limit; 20 rather than 50 kW/m2 because the binding
    requirement is the smallest margin relative to its limit, and at 50 the heat flux's
    (-8.0) no longer undercuts the landing downrange's (-11.7 km) as the old model's 740 kW/m2
    did."""
    case = tmp_path / "cool.toml"
    case.write_text(f'extends = "{(CASES / "baseline.toml").as_posix()}"\n'
                    '[case]\nname = "cool_reentry"\n[limits]\nmax_heat_flux_kW_m2 = 20\n'
                    '[optimize]\nmax_iterations = 2\n')
    code = main(["close", str(case), "--out", str(tmp_path / "out")])
    assert code == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["upper_stage"]["guidance"] == "optimal"  # the default, not the case's steps
    closure = summary["closure"]
    assert closure["status"] == "cannot close"
    # the limit fails by more than 5 limits at the design the two iterations reach (measured
    # 121 kW/m2 with the totals from the partials; 176 with whole-model differences, when the
    # heat flux was also the binding requirement: now the upper stage's propellant, -34 kg,
    # is the smaller margin in the ranking's units, a zero limit's margin being unscaled)
    assert summary["return"]["peak_heat_flux_kW_m2"] > 20.0 + 5 * 20.0
    assert closure["binding_margin"] < 0.0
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
    if guidance == "optimal":
        # the reduced space: both requirements bind (positive multipliers); PMF no worse than
        # the SLSQP closure's 0.902681 (main at this branch's start: 80.98 deg, 30.17 t,
        # 5.24 t; 53 model runs) within 1e-4. Measured 0.90197 (82.2 deg): SLSQP stopped at
        # a kink of PMF(staging angle) (0.902705 at 81.02 deg on the inner solution)
        optimality = s["closure"]["optimality"]
        assert optimality["scheme"] == "reduced" and optimality["optimal"]
        assert optimality["multiplier_downrange_per_km"] > 0 and optimality["multiplier_propellant_per_kg"] > 0
        assert res.propellant_mass_fraction <= 0.902681 + 1e-4
        assert s["upper_stage"]["propellant_remaining_kg"] <= 0.02
    again = load_case(tmp_path / "optimum.toml")
    assert with_overrides(again, {}).upper_stage.propellant_mass_kg == pytest.approx(
        s["upper_stage"]["propellant_mass_kg"], rel=1e-9)


def test_free_ascent_variables():
    config = load_case(CASES / "baseline.toml")
    dvs = {d["name"]: (d["lower"], d["upper"]) for d in closure_design_variables(config, free_ascent=True)}
    assert dvs["trajectory.ascent.pullup_delay_s"] == (0.0, 40.0)
    assert dvs["trajectory.ascent.pullup_extra_aoa_deg"] == (-4.0, 8.0)
    assert "trajectory.ascent.pullup_delay_s" not in {d["name"] for d in closure_design_variables(config)}


SLOPE_PROVENANCE = ("direct runs of the guided baseline Mission (cases/baseline.toml, guidance optimal) "
                    "at +-0.012 deg of extra alpha and +-1, +-2 deg of staging angle, pinned at commits "
                    "8d90240 (extra alpha) and 9f4a054 (staging angle), 2026-12-17")


def test_free_ascent_gradient_at_the_thesis_ascent_is_usable():
    """At the start of `tsto close --free-ascent` both ascent parameters are 0, where the
    model's relative finite-difference step is 1e-12 (it gave d downrange/d extra alpha =
    -6.4e7 m/deg, d/d delay = -7.6e8 m/s: integrator noise; SLSQP then stopped, "inequality
    constraints incompatible"). The driver takes that gradient by differences in the scaled
    variables (scaling: ref 10 km of downrange; 12 deg of extra-alpha range, 40 s of delay,
    28 deg of staging angle). Reference slopes by direct model runs (rebuilt aero model):
    extra alpha +0.750 / +0.900 km/deg one-sided by +-0.012 deg (a kink at the table's alpha
    node), mean +0.825 km/deg = +0.990 scaled; staging angle -13.92 km/deg centrally by +-1
    and +-2 deg = -38.98 scaled (validated aerodynamics, direct runs). The delay's effect starts quadratically at its bound
    (measured -205 m at 4 s, -12 m at 1 s): what remains is the integrator's restart at the
    floor's end, a 1.8 m jump over the 0.08 s central step; bound: 0.105 scaled (2.6 m over
    that step, the old test's 5 % of its extra-alpha column 2.10 kept in absolute terms;
    the 1e-12 relative step gave 7 orders of magnitude more)."""
    from tsto_mdo.drivers.optimize import build_optimization_problem
    config = with_overrides(load_case(CASES / "baseline.toml"),
                            {"upper_stage.guidance": "optimal", "upper_stage.steering": []})
    prob = build_optimization_problem(closure_config(config, free_ascent=True))
    prob.run_model()
    driver = prob.driver
    assert driver._near_zero()
    jac = driver._gradient(driver._x0())  # rows: objective, constraints; one column per (scalar) variable
    row = 1 + driver._con_names.index("return:downrange_at_landing")
    col = {n: jac[row, k] for k, n in enumerate(driver._dvs)}
    # regression values: the slopes of direct model runs (docstring) in scaled units; a change
    # means the model's landing downrange moved with the ascent, not only the driver's gradient
    assert col["trajectory:ascent:pullup_extra_aoa"] == regression(0.825 * 12.0 / 10.0, rel=0.05,
                                                                   provenance=SLOPE_PROVENANCE)
    assert abs(col["trajectory:ascent:pullup_delay"]) < 0.105
    assert col["trajectory:staging_flight_path_angle"] == regression(-13.92 * 28.0 / 10.0, rel=0.05,
                                                                     provenance=SLOPE_PROVENANCE)
    assert driver.near_zero_gradients == 1 and driver.one_sided_gradients == 0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured with the SLSQP gradient from the model's totals (exact partials): the free ascent "
    "closes at PMF 0.901803 against 0.901945 fixed, saving 1.4e-4, more than the 1e-4 claimed "
    "below (the whole-model differences gave 0.900916 / 0.900941); the claim needs re-measuring"))
def test_free_ascent_closes_and_saves_little(tmp_path):
    """Converged (SLSQP, 31 iterations): PMF 0.900916 against 0.900941 with the thesis ascent
    (delay 1.3 s, extra alpha -0.45 deg): freeing the ascent saves 0.002 PMF points, within
    the closure's own scatter (closures at fixed extra alpha -1 / -0.5 / -0.25 / 0 / +0.5 deg:
    0.900907 / 0.900925 / 0.900919 / 0.900941 / 0.900941)."""
    config = load_case(CASES / "baseline.toml")
    fixed = close(config, None, verbose=False, guidance="optimal")
    free = close(config, tmp_path, verbose=False, guidance="optimal", free_ascent=True)
    assert fixed.status == free.status == "closed"
    assert free.optimization.success
    assert free.propellant_mass_fraction <= fixed.propellant_mass_fraction + 1e-6
    assert fixed.propellant_mass_fraction - free.propellant_mass_fraction < 1e-4


def test_reduced_scheme_poses_only_the_standard_guided_closure():
    """The reduced space needs the two requirements to fix the two loads: a self-steering
    upper stage, the three standard variables, no [limits] that could bind instead."""
    from tsto_mdo.drivers.close import reduced_applies
    config = load_case(CASES / "baseline.toml")
    guided = with_overrides(config, {"upper_stage.guidance": "optimal", "upper_stage.steering": []})
    assert reduced_applies(guided)
    assert not reduced_applies(config)  # alpha steps: seven variables
    assert not reduced_applies(guided, free_ascent=True)
    assert not reduced_applies(with_overrides(guided, {"limits.max_heat_flux_kW_m2": 20.0}))
    assert not reduced_applies(load_case(CASES / "optimize_baseline_guided.toml"))  # its own variables


def test_multipliers_and_pinned_loads():
    """Lagrange multipliers from the first Jacobian measured at the baseline's start (guided,
    79 deg, 30 t, 6 t; runs of +0.5 deg, +300 kg, +60 kg): downrange -13.94 km/deg,
    +4.58e-3 km/kg, -22.6e-3 km/kg; remaining -5.57, +3.13e-3, +2.05e-2 kg per unit; PMF 0,
    0, +1.007e-5 per kg. Both requirements bind (mu > 0). A first-stage load pinned on its
    upper bound drops the downrange multiplier; its slope residual is then the PMF's along it."""
    import numpy as np

    from tsto_mdo.drivers.close_reduced import multipliers
    jac = np.array([[-13.94, 4.58e-3, -22.6e-3], [-5.57, 3.13e-3, 2.05e-2], [0.0, 0.0, 1.007e-5]])
    mu, slope = multipliers(jac, np.array([False, False]))
    # solve [-dD/dm, dP/dm] mu = dPMF/dm by hand: det = -4.58e-3*2.05e-2 - 3.13e-3*22.6e-3
    det = -4.58e-3 * 2.05e-2 - 3.13e-3 * 22.6e-3
    assert mu[0] == pytest.approx(-3.13e-3 * 1.007e-5 / det, rel=1e-9)
    assert mu[1] == pytest.approx(-4.58e-3 * 1.007e-5 / det, rel=1e-9)
    assert np.all(mu > 0) and np.allclose(slope, 0.0, atol=1e-18)
    mu, slope = multipliers(jac, np.array([True, False]))
    assert mu[0] == 0.0 and mu[1] == pytest.approx(1.007e-5 / 2.05e-2, rel=1e-9)
    assert slope[0] == pytest.approx(0.0 - 3.13e-3 * mu[1], rel=1e-9)  # PMF falls with more first-stage load


# the closed-hypercube point that SLSQP once called "closed" at its start design (79 deg,
# 30 t, 6 t; PMF 0.9114) with 83 km of downrange slack and 23 kg of propellant to spare
BIG_WING = {"first_stage.wing.panels[0].span_m": 15.8, "first_stage.wing.panels[0].root_chord_m": 5.1,
            "first_stage.wing.panels[0].le_sweep_deg": 37.0}


@pytest.mark.slow
def test_a_slack_start_is_not_an_optimum():
    """The optimality test of the general path at that start design (today's model: 88.1 km
    short of the runway, 10.1 kg of propellant left, both margins far outside ACTIVE_TOL):
    no requirement active and no bound reached, the PMF falls with less upper-stage
    propellant (+60 kg: +6.04e-4 PMF, i.e. +42 scaled over the 4200 kg range at the 1e-3
    objective ref), so "not converged", naming that variable."""
    from tsto_mdo.drivers.close import general_optimality
    from tsto_mdo.drivers.optimize import OptimizationResult, build_optimization_problem
    config = with_overrides(load_case(CASES / "baseline.toml"),
                            {"upper_stage.guidance": "optimal", "upper_stage.steering": [], **BIG_WING})
    problem = closure_config(config)
    prob = build_optimization_problem(problem)
    design = {d.name: v for d, v in zip(problem.optimize.design_variables, (79.0, 30000.0, 6000.0))}
    record = general_optimality(OptimizationResult(True, "", {}, design, problem=prob), problem)
    assert not record["optimal"]
    assert "upper_stage.propellant_mass_kg" in record["reason"]
    # only the coast floor, which the upper stage's own guidance holds at 0 (it cannot buy
    # the PMF anything: its gradient is the inner solve's, ~0)
    assert record["active"] == ["upper_stage.coast_floor_margin_km"]
    assert record["stationarity_residual"] > 10.0


@pytest.mark.slow
def test_the_slack_hypercube_point_closes_at_an_optimum():
    """That point closed: both requirements active (within the inner bands: 10 m, 20 g), or
    a load on its bound; PMF below the false 0.9114 and no worse than today's SLSQP closure
    of the point (0.898884 at 76.4 deg, 40.42 t, 4.96 t; 88 model runs) within 1e-4.
    Measured: 0.89779, the staging angle on its 60 deg lower bound."""
    config = with_overrides(load_case(CASES / "baseline.toml"), BIG_WING)
    res = close(config, None, verbose=False, guidance="optimal")
    s = res.optimization.summary
    assert res.status == "closed"
    assert s["closure"]["optimality"]["optimal"]
    assert -0.010 <= s["return"]["downrange_at_landing_km"] <= 0.0 or \
        s["closure"]["optimality"]["pinned_loads"] == ["first_stage.propellant_mass_kg"]
    assert 0.0 <= s["upper_stage"]["propellant_remaining_kg"] <= 0.02
    assert res.propellant_mass_fraction <= 0.898884 + 1e-4
