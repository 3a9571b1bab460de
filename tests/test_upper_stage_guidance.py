"""Upper-stage guidance "optimal": the linear-tangent law solved per staging state."""
import dataclasses
import math

import numpy as np
import openmdao.api as om
import pytest
from scipy.stats import qmc

from regression import regression
from tsto_mdo.case import CaseError, load_case, with_overrides
from tsto_mdo.constants import G0
from tsto_mdo.physics.orbits import sso_inclination
from tsto_mdo.trajectory.states import StageThrust, StagingState
from tsto_mdo.trajectory.upper_stage import UpperStageInputs, simulate_upper_stage
from tsto_mdo.trajectory.upper_stage_guidance import LinearTangentSteering

# A fixed point: the staging state, upper-stage dry mass and engine (RP-1 / 98 % H2O2,
# 12 kg/s) of the baseline as the model computed it when these tests were written
# (`tsto run cases/baseline.toml`, commit d2f1e43, 2026-12-16); the current baseline stages
# lower and slower (tests/test_component_partials.py takes its point from the model). These
# are inputs: the regression values below are this point's.
THRUST = StageThrust(thrust_vac=39775.4, mass_flow=12.0, exit_area=0.577, quality_factor=0.93)
STAGING = StagingState(time=167.3, altitude=100.578e3, velocity=1863.204,
                       flight_path_angle=math.radians(79.0), downrange=27.93e3)
DRY = 333.1
BASELINE_STEPS = ((-35.0, 170.0), (10.0, 400.0))  # cases/baseline.toml [[upper_stage.steering]]
# provenance of the regression values (tests/regression.py); re-measured at commit 716ce82
# (main), 2026-12-18, on the 2-core shared machine: 24.428 kg, 218.73 km, 1.6903e-5 kg/m
STEPS_REMAINING = ("simulate_upper_stage(inputs('steps')) at STAGING, first pinned at commit d2f1e43 "
                   "(2026-12-16) from `tsto run cases/baseline.toml` of that commit")
INACTIVE_MARGIN = ("simulate_upper_stage(inputs(**INACTIVE)).coast_floor_margin, guidance optimal, "
                   "commit b2b5599 (2026-12-17)")
MULTIPLIER = ("steering_sensitivity(inputs(), solved law).multiplier at STAGING, guidance optimal, "
              "commit b2b5599 (2026-12-17)")


def inputs(guidance="optimal", staging=STAGING, propellant=6000.0, **kw):
    steps = BASELINE_STEPS if guidance == "steps" else ()
    return UpperStageInputs(
        dry_mass=DRY, propellant_mass=propellant, payload_mass=250.0, thrust=THRUST, staging=staging,
        orbit_altitude=600e3, orbit_inclination=sso_inclination(600e3), launch_latitude=math.radians(44.0),
        steering_aoa=tuple(math.radians(a) for a, _ in steps), steering_duration=tuple(d for _, d in steps),
        guidance=guidance, **kw)


def staged(**changes):
    return dataclasses.replace(STAGING, **changes)


@pytest.fixture(scope="module")
def optimal():
    return simulate_upper_stage(inputs())


def test_optimal_reaches_orbit_with_more_propellant_than_the_steps(optimal):
    steps = simulate_upper_stage(inputs("steps"), keep_history=False)
    # regression value (a change: the upper-stage flight or its integration moved)
    assert steps.propellant_remaining == regression(24.42, abs=0.05, provenance=STEPS_REMAINING)
    assert optimal.reached
    assert optimal.apogee_altitude == pytest.approx(600e3, abs=5e3)
    assert optimal.perigee_altitude == pytest.approx(600e3, abs=5e3)
    # measured 49.43 kg: 25 kg more than the grid-searched steps
    assert optimal.propellant_remaining > steps.propellant_remaining + 20.0
    assert optimal.coast_floor_margin >= -1e-6
    # the law's parameters are two pitch angles (upper_stage_guidance.LinearTangentSteering):
    # psi(0) and psi(T_PITCH = 300 s), thrust above the staging horizontal. Measured 26.6 and
    # 8.5 deg: thrust ~26 deg up at staging (alpha ~ -53 deg), pitching down ~18 deg in 300 s
    psi0, psi1 = (math.degrees(p) for p in optimal.steering_parameters)
    assert 15.0 < psi0 < 40.0
    assert 0.0 < psi1 < psi0 - 10.0


def test_optimal_floor_binds_and_is_met(optimal):
    """The least-propellant flight cuts off descending and coasts through a perigee on the
    floor (a Hohmann-like transfer from as low as allowed): the margin is 0 to ~1 mm."""
    assert optimal.cutoff_flight_path_angle < 0.0
    assert optimal.min_altitude == pytest.approx(80e3, abs=1e-3)
    h = optimal.history
    coast = h.segment_slice("coast")
    assert h.altitude[coast].min() == pytest.approx(80e3, abs=200.0)  # sampled every 2 s


def test_budget_identities_hold_in_optimal_mode(optimal):
    b = optimal.budget
    assert b.total == pytest.approx(b.flight_velocity + b.gravity_loss + b.steering_loss, rel=1e-6)
    assert abs(b.closure_error) < 1e-3
    assert b.total == pytest.approx(optimal.ideal_delta_v_rocket, rel=1e-6)
    burn = optimal.burn1_duration + optimal.burn2_duration
    assert 6000.0 - optimal.propellant_remaining == pytest.approx(THRUST.mass_flow * burn, rel=1e-9)
    # energy: the coast conserves the orbit energy (no thrust, no drag)
    h = optimal.history
    coast = h.segment_slice("coast")
    r = 6371e3 + h.altitude[coast]
    mu = G0 * 6371e3 ** 2
    eps = 0.5 * h.velocity[coast] ** 2 - mu / r
    assert np.ptp(eps) < 1e-6 * abs(eps.mean())


def test_history_flies_the_law(optimal):
    """alpha of burn 1 = psi(t) - gamma + (theta - theta_0): the pitch (alpha + gamma - range)
    follows the linear tangent."""
    h = optimal.history
    b1 = h.segment_slice("burn 1")
    t = h.time[b1] - h.time[0]
    law = LinearTangentSteering(*optimal.steering_parameters, optimal.initial_state.range_angle)
    theta = h.downrange[b1] / 6371e3
    pitch = h.alpha[b1] + h.gamma[b1] - (theta - optimal.initial_state.range_angle)
    assert np.allclose(np.tan(pitch), [math.tan(law.pitch(tk)) for tk in t], atol=1e-9)


def _rem(inp, warm):
    return simulate_upper_stage(inp, keep_history=False, warm_start=warm).propellant_remaining


@pytest.mark.parametrize("name, steps", [("velocity", (0.1, 0.3, 1.0)),
                                         ("flight_path_angle", (math.radians(0.005), math.radians(0.02),
                                                                math.radians(0.1)))])
def test_outer_derivative_is_smooth(optimal, name, steps):
    """d(propellant remaining)/d(staging velocity, staging angle), central differences at
    three steps, each solve warm-started from the base solution: agree within 2 %."""
    warm = optimal.guidance_warm_start
    x0 = getattr(STAGING, name)
    d = [(_rem(inputs(staging=staged(**{name: x0 + h})), warm)
          - _rem(inputs(staging=staged(**{name: x0 - h})), warm)) / (2 * h) for h in steps]
    assert abs(d[0]) > 1e-3
    assert d[1] == pytest.approx(d[0], rel=0.02)
    assert d[2] == pytest.approx(d[0], rel=0.02)
    # the solve does not depend on where it starts: cold = warm
    cold = simulate_upper_stage(inputs(staging=staged(**{name: x0 + steps[2]})), keep_history=False)
    assert cold.propellant_remaining == pytest.approx(_rem(inputs(staging=staged(**{name: x0 + steps[2]})),
                                                           warm), abs=1e-4)


def test_unreachable_orbit_gives_a_smooth_deficit(optimal):
    """Too little propellant: no error, reached False, a negative propellant remaining that
    is smooth (nearly linear) in the loading."""
    warm = optimal.guidance_warm_start
    res = [simulate_upper_stage(inputs(propellant=p), keep_history=False, warm_start=warm)
           for p in (5000.0, 5100.0, 5200.0)]
    rem = np.array([r.propellant_remaining for r in res])
    assert all(not r.reached for r in res)
    assert np.all(rem < 0.0) and np.all(np.diff(rem) > 0.0)
    assert abs(rem[2] - 2 * rem[1] + rem[0]) < 0.05 * abs(rem[2] - rem[0])
    for r in res:  # the best law still keeps the coast above the floor
        assert r.coast_floor_margin >= -1e-6
        assert r.perigee_altitude < 600e3 - 5e3  # orbit at real burnout short of the target


def _lhs(n, seed=11):
    """Staging states and loadings a design sweep reaches: speed 1500-2300 m/s, flight-path angle
    60-88 deg, altitude 80-120 km, upper-stage propellant 4-8 t (thrust/weight 0.5-0.9)."""
    u = qmc.LatinHypercube(d=4, seed=seed).random(n)
    lo, hi = np.array([1500.0, 60.0, 80e3, 4000.0]), np.array([2300.0, 88.0, 120e3, 8000.0])
    return lo + u * (hi - lo)


def fly_hypercube(n, seed=11):
    """(case values, results) of the hypercube, each a cold solve."""
    out = []
    for v, g, h, p in _lhs(n, seed):
        st = staged(velocity=float(v), flight_path_angle=math.radians(g), altitude=float(h))
        out.append(((v, g, h, p), simulate_upper_stage(inputs(staging=st, propellant=float(p)),
                                                       keep_history=False)))
    return out


def _check_hypercube(results):
    rem = np.array([r.propellant_remaining for _, r in results])
    margin = np.array([r.coast_floor_margin for _, r in results])
    assert np.all(np.isfinite(rem)) and np.all(np.isfinite(margin))
    for (v, g, h, p), r in results:
        # every case ends on the orbit energy (virtual propellant if short) ...
        assert r.insertion_apogee_altitude == pytest.approx(600e3, abs=5e3)
        assert r.insertion_perigee_altitude == pytest.approx(600e3, abs=5e3)
        # ... and reached exactly when propellant is left and the floor kept
        assert r.reached == (r.propellant_remaining >= 0.0)
        # the coast kept above the floor (it binds in 62 of the 64 cases: the
        # least-propellant flight coasts through a perigee on it)
        assert r.coast_floor_margin >= -1e-3
    # the states span orbit reached with ~360 kg left to short by ~60 kg (measured)
    assert rem.max() > 100.0 and rem.min() < 0.0
    return rem, margin


@pytest.mark.slow  # ~33 s: 16 guidance solves (the 64-case hypercube is slow too)
def test_hypercube_16_no_steering_failures():
    _check_hypercube(fly_hypercube(16))


@pytest.mark.slow
def test_hypercube_64_no_steering_failures():
    _check_hypercube(fly_hypercube(64))


# ------------------------------------------------------------------ component and case
def _component(guidance="optimal", **options):
    """The mission's upper-stage discipline alone (its DisciplineLog counts its evaluations)."""
    from tsto_mdo.components.discipline import DisciplineLog
    from tsto_mdo.groups.mission import UpperStageDiscipline
    p = om.Problem(reports=False)
    us = p.model.add_subsystem("us", UpperStageDiscipline(n_steps=0, guidance=guidance, **options), promotes=["*"])
    us.log = DisciplineLog()
    p.setup()
    vals = {"staging:time": (STAGING.time, "s"), "staging:altitude": (STAGING.altitude, "m"),
            "staging:velocity": (STAGING.velocity, "m/s"),
            "staging:flight_path_angle": (STAGING.flight_path_angle, "rad"),
            "staging:downrange": (STAGING.downrange, "m"), "upper_stage:dry_mass": (DRY, "kg"),
            "upper_stage:propellant_mass": (6000.0, "kg"), "mission:payload_mass": (250.0, "kg"),
            "upper_stage:thrust_vac": (THRUST.thrust_vac, "N"), "upper_stage:mass_flow": (THRUST.mass_flow, "kg/s"),
            "mission:launch_site:latitude": (44.0, "deg"), "mission:orbit_altitude": (600.0, "km"),
            "mission:orbit_inclination": (math.degrees(sso_inclination(600e3)), "deg")}
    for k, (v, u) in vals.items():
        p.set_val(k, v, units=u)
    return p


def test_component_optimal_matches_function_and_partials(optimal):
    p = _component()
    p.run_model()
    assert p.get_val("upper_stage:propellant_remaining")[0] == pytest.approx(optimal.propellant_remaining, abs=1e-5)
    assert p.get_val("upper_stage:coast_floor_margin")[0] == pytest.approx(0.0, abs=1e-3)
    assert p.get_val("upper_stage:orbit:reached")[0] == 1.0
    tot = p.compute_totals(of=["upper_stage:propellant_remaining", "upper_stage:coast_floor_margin"],
                           wrt=["staging:velocity", "staging:flight_path_angle", "upper_stage:propellant_mass",
                                "mission:orbit_inclination"])
    d_v = tot["upper_stage:propellant_remaining", "staging:velocity"][0, 0]
    warm = optimal.guidance_warm_start
    wide = (_rem(inputs(staging=staged(velocity=STAGING.velocity + 1.0)), warm)
            - _rem(inputs(staging=staged(velocity=STAGING.velocity - 1.0)), warm)) / 2.0
    # the envelope-theorem partial (measured 5e-6 off the converged difference, see below)
    assert d_v == pytest.approx(wide, rel=1e-4)
    # an input of the target orbit (set in degrees, a model input in rad): its column too
    d_i = tot["upper_stage:propellant_remaining", "mission:orbit_inclination"][0, 0]
    h = 1e-3
    wide_i = (_rem(dataclasses.replace(inputs(), orbit_inclination=sso_inclination(600e3) + h), warm)
              - _rem(dataclasses.replace(inputs(), orbit_inclination=sso_inclination(600e3) - h), warm)) / (2 * h)
    assert d_i == pytest.approx(wide_i, rel=1e-4)  # measured 2e-7
    # one solve, linearised once: the component is never finite-differenced as a whole
    assert p.model.us.log.evaluations["upper_stage_trajectory"] == 1
    assert p.model.us.log.linearizations["upper_stage_trajectory"] == 1
    # at fixed delta-V one more kg at staging leaves ~m_f/m0 = 0.09 kg more in orbit
    assert 0.05 < tot["upper_stage:propellant_remaining", "upper_stage:propellant_mass"][0, 0] < 0.2
    # the floor stays active: its margin does not move with the staging state
    assert abs(tot["upper_stage:coast_floor_margin", "staging:velocity"][0, 0]) < 1e-3  # m per m/s


def test_component_partials_of_the_constraints_only(optimal):
    """partials_of = the two constraints of a guided optimisation: only their partials are
    declared, and the propellant remaining's is the envelope theorem's (as with all)."""
    cons = ("upper_stage:propellant_remaining", "upper_stage:coast_floor_margin")
    p = _component(partials_of=cons)
    p.run_model()
    tot = p.compute_totals(of=list(cons), wrt=["staging:velocity"])
    warm = optimal.guidance_warm_start
    wide = (_rem(inputs(staging=staged(velocity=STAGING.velocity + 1.0)), warm)
            - _rem(inputs(staging=staged(velocity=STAGING.velocity - 1.0)), warm)) / 2.0
    assert tot[cons[0], "staging:velocity"][0, 0] == pytest.approx(wide, rel=1e-4)
    assert tot[cons[1], "staging:velocity"][0, 0] == 0.0  # the floor binds
    declared = {of for of, wrt in p.model.us._declared_partials_iter() if wrt.endswith("staging:velocity")}
    assert {n.rsplit(".", 1)[-1] for n in declared} >= set(cons)
    assert not any(n.endswith("gravity_loss") for n in declared)
    with pytest.raises(ValueError, match="partials_of names outputs without sensitivities"):
        _component(partials_of=("upper_stage:ideal_delta_v",))


BASELINE = __import__("pathlib").Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


# ------------------------------------------------------------------ sensitivities
# A staging state whose solved coast stays far above the floor (218 km margin): fast and
# steep, with too little propellant to reach the orbit (a deficit of ~70 kg, smooth). It is
# one of the two such states of the 64-case hypercube below (the floor binds in the others).
INACTIVE = dict(staging=staged(velocity=2197.4, flight_path_angle=math.radians(82.44), altitude=113.4e3),
                propellant=4482.0)
# input -> the two steps of the central difference of the whole solve
SOLVE_STEPS = {"staging.velocity": (2.0, 0.5), "staging.flight_path_angle": (2e-3, 5e-4),
               "propellant_mass": (20.0, 5.0)}


def _solve_difference(inp, warm, name, h):
    from tsto_mdo.trajectory.upper_stage_sensitivity import PARAMETERS, QUANTITIES, quantities, shifted
    up, down = (simulate_upper_stage(shifted(inp, name, s * h), keep_history=False, warm_start=warm)
                for s in (1.0, -1.0))
    d = np.concatenate([quantities(up) - quantities(down),
                        np.subtract(up.steering_parameters, down.steering_parameters)]) / (2 * h)
    return dict(zip(QUANTITIES + PARAMETERS, d))


@pytest.mark.parametrize("case", ["floor active",
                                  pytest.param("floor inactive", marks=pytest.mark.slow)])  # ~25 s each
def test_sensitivities_match_a_converged_difference_of_the_solve(optimal, case):
    """The envelope-theorem and KKT sensitivities (upper_stage_sensitivity.py) against a
    central difference of the whole solve (re-solved at every point) at two steps.
    Measured: the two steps agree to <= 1.4e-4 (<= 5e-6 for the propellant remaining); the
    propellant remaining (envelope theorem, multiplier term included when the floor binds)
    within 5.4e-6 of the smaller step, the other outputs (through dp*/dx) within 2e-4."""
    from tsto_mdo.trajectory.upper_stage_sensitivity import steering_sensitivity
    if case == "floor active":
        inp, base = inputs(), optimal
    else:
        inp = inputs(**INACTIVE)
        base = simulate_upper_stage(inp, keep_history=False)
    sens = steering_sensitivity(inp, base.steering_parameters)
    assert sens.floor_active == (case == "floor active")
    # regression value of the inactive state (a change: its solved coast moved; the state was
    # chosen for a margin far from 0, which is what the test needs)
    assert base.coast_floor_margin == (pytest.approx(0.0, abs=1e-3) if sens.floor_active else
                                       regression(218e3, abs=2e3, provenance=INACTIVE_MARGIN))
    # the floor's multiplier, 0.17 kg per 10 km of floor relief: a regression value (a change:
    # the solved law or the floor's cost moved); 0 when inactive (KKT: no binding floor)
    assert sens.multiplier == (regression(1.69e-5, rel=0.01, provenance=MULTIPLIER) if sens.floor_active
                               else 0.0)
    assert sens.flights == 9 + 10 * 12
    if sens.floor_active:  # the constraints alone: no dp*/dx needed, the same numbers
        cheap = steering_sensitivity(inp, base.steering_parameters,
                                     of=("propellant_remaining", "coast_floor_margin"))
        assert cheap.flights == 9 + 2 * 12
        assert cheap.jacobian == {q: sens.jacobian[q] for q in cheap.jacobian}
    checked = ("propellant_remaining", "coast_floor_margin", "budget.gravity_loss",
               "cutoff_flight_path_angle", "burn2_duration", "pitch0")
    for name, (h_wide, h) in SOLVE_STEPS.items():
        wide, fine = (_solve_difference(inp, base.guidance_warm_start, name, s) for s in (h_wide, h))
        for q in checked:
            exact = sens.jacobian[q][name]
            if q == "coast_floor_margin" and sens.floor_active:
                assert exact == 0.0 and abs(fine[q]) < 1e-3 * 1e4 * max(h, 1e-3)  # held on the floor
                continue
            rel = 2e-5 if q == "propellant_remaining" else 1e-3
            assert wide[q] == pytest.approx(fine[q], rel=rel), (name, q, "difference not converged")
            assert exact == pytest.approx(fine[q], rel=rel), (name, q)


def _component_outputs(p):
    return {k: float(v["val"][0]) for k, v in p.model.us.list_outputs(out_stream=None, prom_name=True,
                                                                      return_format="dict").items()}


def test_component_result_does_not_depend_on_the_order_of_evaluation():
    """Design A then B against B then A (each problem warm-starts the second solve from the
    first): every output agrees to 1e-9 relative; the coast-floor margin, ~0 on the floor,
    to 1e-9 of the floor altitude (8e-5 m). Measured: <= 3e-11 relative, margin <= 1e-6 m."""
    designs = {"a": (STAGING.velocity + 2.0, STAGING.flight_path_angle),
               "b": (STAGING.velocity, STAGING.flight_path_angle + math.radians(0.2))}
    runs = {}
    for order in ("ab", "ba"):
        p = _component()
        for design in order:
            v, g = designs[design]
            p.set_val("staging:velocity", v, units="m/s")
            p.set_val("staging:flight_path_angle", g, units="rad")
            p.run_model()
            runs[order, design] = _component_outputs(p)
    for design in "ab":
        first, second = runs["ab", design], runs["ba", design]
        for k, v in first.items():
            if k.endswith("coast_floor_margin"):
                assert second[k] == pytest.approx(v, abs=1e-9 * 80e3), k
            else:
                assert second[k] == pytest.approx(v, rel=1e-9, abs=1e-300), k


def test_case_key_guidance():
    config = load_case(BASELINE)
    assert config.upper_stage.guidance == "steps"
    with pytest.raises(CaseError, match="allowed values are 'steps', 'optimal', 'dymos'"):
        with_overrides(config, {"upper_stage.guidance": "pid"})
    from tsto_mdo.groups.mission import build_mission_problem
    with pytest.raises(CaseError, match="upper_stage.steering: 2 steps given"):
        build_mission_problem(with_overrides(config, {"upper_stage.guidance": "optimal"}))
    with pytest.raises(ValueError, match="chooses its own steering"):
        UpperStageInputs(DRY, 6000.0, 250.0, THRUST, STAGING, 600e3, 1.7, 0.77, steering_aoa=(0.1,),
                         steering_duration=(10.0,), guidance="optimal")


def test_guidance_switches_with_one_key_in_a_derived_case(tmp_path):
    """A case extending the baseline (which flies steps) switches to "optimal" with the one
    key: the inherited steps are not flown, so not inherited; steps the same file sets beside
    that guidance are refused; a further derived file inherits the switch."""
    from tsto_mdo.groups.mission import build_mission_problem
    one = tmp_path / "one.toml"
    one.write_text(f'extends = "{BASELINE.as_posix()}"\n[case]\nname = "one"\n'
                   '[upper_stage]\nguidance = "optimal"\n')
    config = load_case(one)
    assert config.upper_stage.guidance == "optimal" and config.upper_stage.steering == ()
    build_mission_problem(config)  # no "steps given" refusal
    two = tmp_path / "two.toml"
    two.write_text('extends = "one.toml"\n[case]\nname = "two"\n')
    assert load_case(two).upper_stage.steering == ()
    both = tmp_path / "both.toml"
    both.write_text(f'extends = "{BASELINE.as_posix()}"\n[case]\nname = "both"\n'
                    '[upper_stage]\nguidance = "optimal"\n'
                    '[[upper_stage.steering]]\naoa_deg = -30\nduration_s = 100\n')
    with pytest.raises(CaseError, match="upper_stage.steering: 1 steps given"):
        build_mission_problem(load_case(both))
    # a derived file that keeps the steps' guidance keeps the steps
    steps = tmp_path / "steps.toml"
    steps.write_text(f'extends = "{BASELINE.as_posix()}"\n[case]\nname = "s"\n[upper_stage]\nguidance = "steps"\n')
    assert len(load_case(steps).upper_stage.steering) == 2


def test_dymos_mode_without_its_solver_is_a_case_error():
    import importlib.util
    if importlib.util.find_spec("tsto_mdo.trajectory.upper_stage_dymos") is not None:
        pytest.skip("the Dymos reference solver is installed")
    with pytest.raises(CaseError, match="guidance = \"dymos\""):
        simulate_upper_stage(inputs("dymos"))
    from tsto_mdo.groups.mission import build_mission_problem
    config = with_overrides(load_case(BASELINE), {"upper_stage.guidance": "dymos", "upper_stage.steering": []})
    with pytest.raises(CaseError, match="guidance = \"dymos\""):
        build_mission_problem(config)


def test_mission_in_optimal_mode_reports_margin_and_constraint():
    """`tsto run` of the baseline with guidance "optimal": the same staging state as the
    steps run (the upper stage does not feed back), more left than a step profile that
    reaches orbit, the coast-floor margin in the summary and among the pass/fail constraints.
    The case's own steps (-35 deg for 170 s) no longer reach orbit from this staging (their
    coast falls below the floor), so the step flight compared is the case's with its
    pitch-over shortened to 150 s (measured: reaches, 8.1 kg left; optimal 36.1 kg)."""
    from tsto_mdo.drivers.optimize import constraint_specs
    from tsto_mdo.drivers.run_case import run_case
    from tsto_mdo.groups.mission import mission_names
    config = with_overrides(load_case(BASELINE), {"upper_stage.guidance": "optimal", "upper_stage.steering": []})
    summary = run_case(config, plots=False).summary
    us = summary["upper_stage"]
    steps = run_case(with_overrides(load_case(BASELINE), {"upper_stage.steering[0].duration_s": 150.0}),
                     plots=False).summary
    assert steps["upper_stage"]["orbit"]["reached"]
    assert summary["staging"] == pytest.approx(steps["staging"], rel=1e-12)
    assert us["guidance"] == "optimal"
    assert us["orbit"]["reached"]
    assert us["propellant_remaining_kg"] > steps["upper_stage"]["propellant_remaining_kg"]
    # the least-propellant law leans on the floor: the margin is the active constraint [km]
    assert us["coast_floor_margin_km"] == pytest.approx(0.0, abs=1e-6)
    assert -10.0 < us["steering_law"]["pitch_300_s_after_staging_deg"] < us["steering_law"]["pitch_at_staging_deg"]
    assert "upper_stage:coast_floor_margin" in mission_names(config)[1]  # the constraint's output
    names = [c[0] for c in constraint_specs(config)]
    assert "upper_stage.coast_floor_margin_km" in names
    assert "upper_stage.cutoff_flight_path_angle_deg" not in names  # cuts off descending by design


def test_floor_above_the_orbit_is_degenerate_input():
    with pytest.raises(om.AnalysisError, match="coast floor .* is not below the target orbit"):
        simulate_upper_stage(inputs(coast_floor_altitude=600e3))
