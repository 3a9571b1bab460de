"""Upper-stage trajectory (thesis section 3.2) and its OpenMDAO component."""
import math

import numpy as np
import openmdao.api as om
import pytest

from tsto_mdo.constants import G0, R_EARTH
from tsto_mdo.reporting.tolerances import rel_tol
from tsto_mdo.physics.orbits import MU_EQ314, InPlaneState, hohmann_delta_v, sso_inclination
from tsto_mdo.trajectory.states import StageThrust, StagingState
from tsto_mdo.trajectory.upper_stage import (HISTORY_DT, UpperStageInputs, fly_from_state,
                                             simulate_upper_stage)
from tsto_mdo.trajectory.upper_stage_flight import inertial_staging

# Thesis Table 4.1 upper stage: dry 308 kg, propellant 6000 kg, payload 250 kg, 39.8 kN, 338 s
THRUST = StageThrust(thrust_vac=39.8e3, mass_flow=39.8e3 / (338.0 * G0), exit_area=0.58,
                     quality_factor=0.93)
# Table 4.5 baseline column [m/s]
TABLE_4_5 = {"flight_velocity": 5860.9, "gravity_loss": 1971.8, "steering_loss": 318.4,
             "total": 8151.1}
# Staging state from the thesis numbers (Table 4.1/4.2): 1768.3 m/s at 79 deg, Earth-relative.
# The thesis does not print the staging altitude; 80 km is taken: the first stage burns
# out ~170 s after a near-vertical climb whose vertical speed reaches 1736 m/s, and the
# text says staging happens "close to or above 100 km". The upper-stage result hardly
# depends on it (60 -> 100 km changes the propellant left by 4 kg).
STAGING = StagingState(time=170.0, altitude=80e3, velocity=1768.3,
                       flight_path_angle=math.radians(79.0), downrange=25e3)
# Steering of cases/baseline.toml: -33 deg for 150 s, then +10 deg (burn 1 ends inside it)
BASELINE_STEERING = ((-33.0, 150.0), (10.0, 400.0))


def inputs(propellant=6000.0, staging=STAGING, steering=BASELINE_STEERING, **kw):
    return UpperStageInputs(
        dry_mass=308.0, propellant_mass=propellant, payload_mass=250.0, thrust=THRUST,
        staging=staging, orbit_altitude=600e3, orbit_inclination=sso_inclination(600e3),
        launch_latitude=math.radians(44.0),
        steering_aoa=tuple(math.radians(a) for a, _ in steering),
        steering_duration=tuple(d for _, d in steering), **kw)


@pytest.fixture(scope="module")
def baseline():
    return simulate_upper_stage(inputs())


def test_hohmann_transfer_with_high_thrust():
    """Circular 200 km -> 600 km by burn-coast-burn at thrust/weight ~ 20."""
    r1, r2 = R_EARTH + 200e3, R_EARTH + 600e3
    state = InPlaneState(radius=r1, range_angle=0.0, velocity=math.sqrt(MU_EQ314 / r1),
                         flight_path_angle=0.0)
    thrust = StageThrust(thrust_vac=2.0e5, mass_flow=2.0e5 / (320.0 * G0), exit_area=0.1,
                         quality_factor=1.0)
    res = fly_from_state(state, m0=1000.0, m_burnout=600.0, thrust=thrust, orbit_altitude=600e3)
    dv1, dv2 = hohmann_delta_v(r1, r2)
    assert res.budget.total == pytest.approx(dv1 + dv2, rel=0.01)
    assert res.insertion_apogee_altitude == pytest.approx(600e3, abs=1e3)
    assert res.insertion_perigee_altitude == pytest.approx(600e3, abs=1e3)
    # the coast is half an ellipse
    a = 0.5 * (r1 + r2)
    assert res.coast_duration == pytest.approx(math.pi * math.sqrt(a ** 3 / MU_EQ314), rel=0.01)
    assert res.reached and res.propellant_remaining > 0


def test_budget_identities(baseline):
    b = baseline.budget
    assert b.total == pytest.approx(b.flight_velocity + b.gravity_loss + b.steering_loss, rel=1e-3)
    assert abs(b.closure_error) < 1e-3  # by construction: integration error only [m/s]
    assert b.total == pytest.approx(baseline.ideal_delta_v_rocket, rel=1e-3)
    # propellant used must match the constant mass flow over the two burns
    burn = baseline.burn1_duration + baseline.burn2_duration
    assert 6000.0 - baseline.propellant_remaining == pytest.approx(THRUST.mass_flow * burn, rel=1e-9)


def test_baseline_reaches_600_km_circular(baseline):
    assert baseline.reached
    assert baseline.propellant_remaining >= 0.0
    assert baseline.apogee_altitude == pytest.approx(600e3, abs=5e3)
    assert baseline.perigee_altitude == pytest.approx(600e3, abs=5e3)
    assert math.degrees(baseline.inclination) == pytest.approx(97.8, abs=0.05)
    assert baseline.propellant_mass_fraction == pytest.approx(6000 / 6558, rel=1e-12)


def test_baseline_budget_matches_table_4_5(baseline):
    d = baseline.delta_v_dict()
    assert d["flight_velocity"] == pytest.approx(TABLE_4_5["flight_velocity"],
                                                rel=rel_tol("upper_stage_delta_v.flight_velocity"))
    assert d["gravity_loss"] == pytest.approx(TABLE_4_5["gravity_loss"],
                                                rel=rel_tol("upper_stage_delta_v.gravity_loss"))
    assert d["total"] == pytest.approx(TABLE_4_5["total"], rel=rel_tol("upper_stage_delta_v.total"))
    # flight velocity = inertial circular speed at 600 km - inertial staging speed
    assert d["flight_velocity"] == pytest.approx(
        math.sqrt(MU_EQ314 / (R_EARTH + 600e3)) - baseline.initial_state.velocity, rel=1e-6)
    # the cross-track staging velocity (Fig. 3.7) is real but cheap to remove by yaw
    assert 250.0 < baseline.cross_track_velocity < 350.0
    assert baseline.yaw_loss_estimate < 10.0


def test_lower_staging_angle_lowers_gravity_loss(baseline):
    """Table 4.5 direction. Same pitch-over (-33 deg, then +10 deg), the negative step
    shortened so the coast to apogee lasts about as long as the baseline's (~15 min):
    125 s at 75 deg, 95 s at 70 deg (less pitch-over needed from a shallower start)."""
    losses = {79: baseline.budget.gravity_loss}
    for gam, d1 in ((75, 125.0), (70, 95.0)):
        st = StagingState(170.0, 80e3, 1768.3, math.radians(gam), 25e3)
        r = simulate_upper_stage(inputs(staging=st, steering=((-33.0, d1), (10.0, 400.0))))
        assert r.reached
        assert 600.0 < r.coast_duration < 1200.0
        losses[gam] = r.budget.gravity_loss
    assert losses[75] < losses[79]
    assert losses[70] < losses[75]


def test_too_little_propellant_reports_deficit_without_raising():
    res = [simulate_upper_stage(inputs(propellant=p), keep_history=False) for p in (5600, 5700, 5800)]
    for r in res:
        assert not r.reached
        assert r.propellant_remaining < 0.0
        # orbit achieved at real burnout falls short of the target
        assert r.perigee_altitude < 600e3 - 5e3
    rem = np.array([r.propellant_remaining for r in res])
    assert np.all(np.diff(rem) > 0)  # more propellant, smaller deficit
    # smooth: nearly linear over 200 kg (second difference << first)
    assert abs(rem[2] - 2 * rem[1] + rem[0]) < 0.1 * abs(rem[2] - rem[0])


def test_propellant_remaining_smooth_in_staging_velocity():
    """Central differences at three step sizes agree: no event-induced noise or jumps."""
    def rem(v):
        st = StagingState(170.0, 80e3, v, math.radians(79.0), 25e3)
        return simulate_upper_stage(inputs(staging=st), keep_history=False).propellant_remaining
    v0 = 1768.3
    d = [(rem(v0 + h) - rem(v0 - h)) / (2 * h) for h in (0.05, 0.2, 1.0)]
    assert np.isfinite(d).all() and abs(d[0]) > 1e-3
    assert d[0] == pytest.approx(d[1], rel=0.02)
    assert d[1] == pytest.approx(d[2], rel=0.02)


def test_staging_below_the_ground_raises_and_a_low_coast_is_a_negative_margin():
    below = StagingState(170.0, -10.0, 1768.3, math.radians(79.0), 25e3)
    with pytest.raises(om.AnalysisError, match="below the ground"):
        simulate_upper_stage(inputs(staging=below))
    # too much pitch-down for a 70 deg staging: the arc dips into the atmosphere. The step
    # steering flies on below the 80 km floor and reports it (an infeasible design is a
    # result, not an error): the margin is min altitude - floor, negative, orbit not reached
    st = StagingState(170.0, 80e3, 1768.3, math.radians(70.0), 25e3)
    r = simulate_upper_stage(inputs(staging=st, steering=((-33.0, 150.0), (10.0, 400.0))))
    assert not r.reached
    assert r.coast_floor_margin < 0.0
    assert r.coast_floor_margin == pytest.approx(r.min_altitude - 80e3, abs=1e-6)  # its definition
    assert np.isfinite(r.propellant_remaining)


def test_a_burn_into_the_ground_is_an_orbit_not_reached_with_its_margin():
    """The steps cannot steer away from the ground: a slow, low staging (a heavy first stage,
    as the dry-mass draws of cases/uq_baseline.toml give) is flown on through it and is a
    result, orbit not reached, not an AnalysisError (the rule: an infeasible design is a
    result). The self-steering solve still treats a trial law into the ground as an error."""
    st = StagingState(170.0, 71e3, 1270.0, math.radians(79.0), 25e3)
    state0, _, m0, m_burnout = inertial_staging(inputs(staging=st))
    law = inputs(staging=st)
    with pytest.raises(om.AnalysisError, match="hits the ground during burn 1"):
        fly_from_state(state0, m0, m_burnout, THRUST, 600e3, law.steering_aoa, law.steering_duration,
                       floor_is_error=False)
    r = simulate_upper_stage(inputs(staging=st))
    h = r.history
    assert not r.reached
    assert np.min(h.altitude[h.segment_slice("burn 1")]) < 0.0  # it did go through the ground
    assert r.coast_floor_margin == pytest.approx(r.min_altitude - 80e3, abs=1e-6)
    # the lowest point (an apsis, located by an event) against the 1 s history's lowest sample
    assert r.min_altitude == pytest.approx(np.min(h.altitude), abs=100.0)
    assert r.min_altitude < -80e3


def test_a_dip_of_burn_1_below_the_floor_counts_in_the_margin():
    """Burn 1 pitched down then up: its lowest point (gamma crossing 0 upwards, 45.0 km) lies
    below the coast's (50.3 km, the cut-off climbing): the margin is that of the lower one."""
    st = StagingState(170.0, 71e3, 1270.0, math.radians(79.0), 25e3)
    r = simulate_upper_stage(inputs(staging=st, steering=((-33.0, 150.0), (30.0, 400.0))))
    h = r.history
    low_burn1 = np.min(h.altitude[h.segment_slice("burn 1")])
    assert low_burn1 < np.min(h.altitude[h.segment_slice("coast")]) - 1e3
    assert r.min_altitude == pytest.approx(low_burn1, abs=100.0)
    assert r.coast_floor_margin < 0.0 and not r.reached


def test_history_is_continuous_and_time_offset(baseline):
    h = baseline.history
    assert h.segments == ["burn 1", "coast", "burn 2"]
    assert h.time[0] == pytest.approx(STAGING.time)
    assert h.altitude[0] == pytest.approx(80e3)
    assert np.all(np.diff(h.time) >= 0)
    m = h.mass
    assert m[-1] == pytest.approx(558.0 + baseline.propellant_remaining, rel=1e-9)
    b1 = h.segment_slice("burn 1")
    assert set(np.round(np.degrees(np.unique(h.alpha[b1])), 6)) <= {-33.0, 10.0, 0.0}
    # burn 2 holds gamma = 0: alpha from m (g - V^2/r) / T, falling to 0 at circular speed
    b2 = h.segment_slice("burn 2")
    assert np.all(np.abs(h.gamma[b2]) < 1e-6)
    assert abs(h.alpha[b2][-1]) < 1e-4 and np.all(np.diff(h.alpha[b2]) <= 1e-12)


def test_bad_inputs_are_clear_errors():
    with pytest.raises(ValueError, match="propellant_mass"):
        inputs(propellant=-1.0)
    with pytest.raises(ValueError, match="same length"):
        UpperStageInputs(308.0, 6000.0, 250.0, THRUST, STAGING, 600e3, 1.7, 0.77,
                         steering_aoa=(0.1,), steering_duration=())


# ------------------------------------------------------------------ steps ended by gamma
def _gamma_at_step_end(res, t_end):
    h = res.history
    return float(np.interp(t_end, h.time - h.time[0], h.gamma))


def test_step_ends_at_its_flight_path_angle():
    """(-33 deg, up to 400 s, end at 40 deg): the pitch-over stops when the inertial
    flight-path angle crosses 40 deg, well before 400 s, and the next step takes over."""
    end = math.radians(40.0)
    res = simulate_upper_stage(inputs(steering=((-33.0, 400.0), (10.0, 400.0)),
                                      steering_end_gamma=(end, math.nan)))
    h = res.history
    a = np.degrees(h.alpha)
    t = h.time - h.time[0]
    t_switch = t[np.flatnonzero(a > 0.0)[0]]  # first sample flown at +10 deg
    assert 0.0 < t_switch < 400.0
    assert math.degrees(_gamma_at_step_end(res, t_switch)) == pytest.approx(40.0, abs=0.2)
    # until the switch the angle only fell from the staging value towards 40 deg
    assert np.all(np.degrees(h.gamma[t < t_switch - HISTORY_DT]) > 40.0)
    assert res.reached


def test_unreached_end_angle_is_the_duration_step(baseline):
    """An end angle the step never crosses (and NaN) leave the flight unchanged."""
    never = simulate_upper_stage(inputs(steering_end_gamma=(math.radians(-80.0), math.nan)))
    nan = simulate_upper_stage(inputs(steering_end_gamma=(math.nan, math.nan)))
    for r in (never, nan):
        assert r.propellant_remaining == pytest.approx(baseline.propellant_remaining, abs=1e-6)


def test_end_angle_keeps_a_slow_staging_flyable():
    """A staging 100 m/s slower than the thesis's: the fixed 150 s pitch-over leaves the
    stage descending at cut-off and the coast dips below the 80 km floor; ending the same
    pitch-over at the flight-path angle it reaches at 150 s from the nominal staging (36 deg,
    the attitude the profile was tuned for) keeps it flyable, with about the nominal
    propellant left (measured: 22.2 kg against 20.3 kg). The fixed pitch-over's low coast
    is reported as a negative floor margin (orbit not reached), not raised."""
    slow = StagingState(170.0, 80e3, 1668.3, math.radians(79.0), 25e3)
    nominal = simulate_upper_stage(inputs())
    g150 = _gamma_at_step_end(nominal, 150.0)
    fixed = simulate_upper_stage(inputs(staging=slow))
    assert not fixed.reached and fixed.coast_floor_margin < 0.0 and fixed.min_altitude < 80e3
    res = simulate_upper_stage(inputs(staging=slow, steering=((-33.0, 400.0), (10.0, 400.0)),
                                      steering_end_gamma=(g150, math.nan)))
    assert res.reached and res.coast_floor_margin > 0.0
    assert res.min_altitude > 80e3
    assert res.propellant_remaining == pytest.approx(nominal.propellant_remaining, abs=5.0)


def test_end_angle_counts_only_crossings_from_the_starting_side():
    """A step starting at (or a hair past) its end angle: skipped, or flown its whole
    duration when the angle moves away, never decided by rounding. Here step 2 (-33 deg
    for 100 s) starts at 40 deg, where step 1 ended, with the same end angle: skipped."""
    steer = ((-33.0, 400.0), (-33.0, 100.0), (10.0, 400.0))
    one = simulate_upper_stage(inputs(steering=((-33.0, 400.0), (10.0, 400.0)),
                                      steering_end_gamma=(math.radians(40.0), math.nan)),
                               keep_history=False)
    same = simulate_upper_stage(inputs(steering=steer, steering_end_gamma=(
        math.radians(40.0), math.radians(40.0), math.nan)), keep_history=False)
    assert same.propellant_remaining == pytest.approx(one.propellant_remaining, abs=1e-6)
    # end angles just either side of the staging angle (1e-6 rad, outside the 1e-9 rad
    # "already there" band): the -33 deg step falls away from the one above (flies its
    # 150 s: the nominal flight); a leading -20 deg step reaches the one below within
    # milliseconds (the nominal flight again)
    g0 = simulate_upper_stage(inputs(), keep_history=True).history.gamma[0]
    full = simulate_upper_stage(inputs(), keep_history=False).propellant_remaining
    above = simulate_upper_stage(inputs(steering_end_gamma=(g0 + 1e-6, math.nan)), keep_history=False)
    below = simulate_upper_stage(inputs(steering=((-20.0, 400.0),) + BASELINE_STEERING,
                                        steering_end_gamma=(g0 - 1e-6, math.nan, math.nan)),
                                 keep_history=False)
    assert above.propellant_remaining == pytest.approx(full, abs=1e-6)
    assert below.propellant_remaining == pytest.approx(full, abs=0.01)
    assert below.burn1_duration == pytest.approx(above.burn1_duration, abs=0.01)


def test_end_angle_length_and_range_checked():
    with pytest.raises(ValueError, match="steering_end_gamma"):
        inputs(steering_end_gamma=(0.3,))
    with pytest.raises(ValueError, match="end flight-path angle"):
        inputs(steering_end_gamma=(2.0, math.nan))
    state = InPlaneState(radius=R_EARTH + 80e3, range_angle=0.0, velocity=2000.0,
                         flight_path_angle=1.0)
    with pytest.raises(ValueError, match="equally long"):
        fly_from_state(state, 6558.0, 558.0, THRUST, 600e3, steering_aoa=(0.1, 0.2),
                       steering_duration=(10.0, 10.0), steering_end_gamma=(0.5,))
    from tsto_mdo.components.upper_stage_trajectory import UpperStageTrajectory
    p = om.Problem()
    p.model.add_subsystem("us", UpperStageTrajectory(n_steps=2, end_on_gamma=(True,)))
    with pytest.raises(ValueError, match="end_on_gamma has 1 entries for 2 steering steps"):
        p.setup()


# ------------------------------------------------------------------ OpenMDAO component
def _problem(**options):
    from tsto_mdo.components.upper_stage_trajectory import UpperStageTrajectory
    p = om.Problem()
    p.model.add_subsystem("us", UpperStageTrajectory(n_steps=2, **options), promotes=["*"])
    p.setup(force_alloc_complex=False)
    p.set_val("staging:altitude", 80.0, units="km")
    p.set_val("staging:velocity", 1768.3, units="m/s")
    p.set_val("staging:flight_path_angle", 79.0, units="deg")
    p.set_val("staging:downrange", 25.0, units="km")
    p.set_val("upper_stage:dry_mass", 308.0, units="kg")
    p.set_val("upper_stage:propellant_mass", 6000.0, units="kg")
    p.set_val("mission:payload_mass", 250.0, units="kg")
    p.set_val("upper_stage:thrust_vac", 39.8, units="kN")
    p.set_val("upper_stage:mass_flow", THRUST.mass_flow, units="kg/s")
    p.set_val("upper_stage:steering:aoa", [-33.0, 10.0], units="deg")
    p.set_val("upper_stage:steering:duration", [150.0, 400.0], units="s")
    p.set_val("mission:launch_site:latitude", 44.0, units="deg")
    p.set_val("mission:orbit_altitude", 600.0, units="km")
    p.set_val("mission:orbit_inclination", math.degrees(sso_inclination(600e3)), units="deg")
    return p


def test_component_matches_function_and_partials_are_finite(baseline):
    p = _problem()
    p.run_model()
    assert p.get_val("upper_stage:propellant_remaining")[0] == pytest.approx(baseline.propellant_remaining, rel=1e-9)
    assert p.get_val("upper_stage:orbit:reached")[0] == 1.0
    assert p.get_val("upper_stage:delta_v:total")[0] == pytest.approx(baseline.budget.total, rel=1e-9)
    assert p.get_val("upper_stage:orbit:perigee_altitude", units="km")[0] == pytest.approx(600.0, abs=5.0)
    totals = p.compute_totals(
        of=["upper_stage:propellant_remaining", "upper_stage:propellant_mass_fraction_traj"],
        wrt=["staging:velocity", "staging:flight_path_angle", "upper_stage:propellant_mass", "upper_stage:steering:aoa",
             "upper_stage:steering:duration"])
    for key, val in totals.items():
        assert np.all(np.isfinite(val)), key
    d_v = totals["upper_stage:propellant_remaining", "staging:velocity"][0, 0]
    d_m = totals["upper_stage:propellant_remaining", "upper_stage:propellant_mass"][0, 0]
    # at a fixed delta-V, m_end = m0 exp(-dV/c): one more kg at staging leaves only
    # m_f/m0 = 558/6558 = 0.085 kg more at insertion (the trajectory shifts it a little)
    assert 0.05 < d_m < 0.2
    # derivative agrees with a wide central difference of the plain function (smoothness)
    def rem(v):
        st = StagingState(170.0, 80e3, v, math.radians(79.0), 25e3)
        return simulate_upper_stage(inputs(staging=st), keep_history=False).propellant_remaining
    assert d_v == pytest.approx((rem(1770.3) - rem(1766.3)) / 4.0, rel=0.03)
    # propellant fraction has its exact derivative: dry+payload / m0^2
    assert totals["upper_stage:propellant_mass_fraction_traj", "upper_stage:propellant_mass"][0, 0] == pytest.approx(558.0 / 6558.0 ** 2, rel=1e-4)


@pytest.fixture(scope="module")
def chained():
    """Chained to the real first-stage simulation (vehicle model -> aero -> first stage) with
    the thesis masses: the case file's steering, and the same with its pitch-over re-chosen
    for this staging (see test_repitched_baseline_from_real_first_stage)."""
    import dataclasses
    from pathlib import Path

    from tsto_mdo.case import load_case
    from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
    from tsto_mdo.trajectory.first_stage import simulate_first_stage

    config = load_case(Path(__file__).resolve().parents[1] / "cases" / "baseline.toml")
    fs = simulate_first_stage(first_stage_inputs_from_case(
        config, dry_mass=6998.0, propellant_mass=30000.0, upper_stage_mass=6558.0))
    case_inputs = UpperStageInputs.from_case(config, fs.staging, THRUST, dry_mass=308.0)
    repitched = dataclasses.replace(case_inputs, steering_duration=(150.0,) + case_inputs.steering_duration[1:])
    return fs, simulate_upper_stage(case_inputs), simulate_upper_stage(repitched)


def test_baseline_case_from_real_first_stage(chained):
    """The case's steps (-35 deg for 170 s, grid-searched on the old model's 1863 m/s staging)
    from this model's slower staging (~1785 m/s, the rebuilt supersonic drag): burn 1 ends
    descending and the coast falls below the 80 km floor. Reported, not raised: a negative
    floor margin, orbit not reached, while the insertion burn itself still ends on the
    600 km circle."""
    fs, res, _ = chained
    assert fs.staging.velocity < 1863.0  # the staging the steps were tuned on
    assert not res.reached
    assert res.coast_floor_margin < 0.0
    assert res.coast_floor_margin == pytest.approx(res.min_altitude - 80e3, abs=1e-6)
    assert res.apogee_altitude == pytest.approx(600e3, abs=5e3)
    assert res.perigee_altitude == pytest.approx(600e3, abs=5e3)
    assert res.history.time[0] == pytest.approx(fs.staging.time)


def test_repitched_baseline_from_real_first_stage(chained):
    """The case's -35 deg step shortened from 170 s to 150 s (scenario input, re-chosen because
    the case's steps no longer reach orbit from this staging, see above): burn 1 ends climbing
    (measured +2.2 deg, the case's >= 1 deg criterion) and coasts ~19 min to apogee. It reaches
    600 km circular and its budget meets Table 4.5 (flight velocity, gravity loss, total;
    measured -1.3 %, -2.8 %, -1.9 %). This replaces the strict xfail on the total, which the
    old model's faster staging (5 % above the thesis's) missed by 3.3 %."""
    fs, _, res = chained
    assert res.reached and res.propellant_remaining >= 0.0 and res.coast_floor_margin > 0.0
    assert res.apogee_altitude == pytest.approx(600e3, abs=5e3)
    assert res.perigee_altitude == pytest.approx(600e3, abs=5e3)
    assert res.budget.flight_velocity == pytest.approx(TABLE_4_5["flight_velocity"],
                                                rel=rel_tol("upper_stage_delta_v.flight_velocity"))
    assert res.budget.gravity_loss == pytest.approx(TABLE_4_5["gravity_loss"],
                                                rel=rel_tol("upper_stage_delta_v.gravity_loss"))
    assert res.budget.total == pytest.approx(TABLE_4_5["total"], rel=rel_tol("upper_stage_delta_v.total"))
    assert res.history.time[0] == pytest.approx(fs.staging.time)


def test_component_end_angle_matches_function_and_has_its_partial():
    p = _problem(end_on_gamma=(True, False))
    p.set_val("upper_stage:steering:duration", [400.0, 400.0], units="s")
    p.set_val("upper_stage:steering:end_flight_path_angle", [40.0, 0.0], units="deg")  # entry 2 is not flown
    p.run_model()
    ref = simulate_upper_stage(inputs(steering=((-33.0, 400.0), (10.0, 400.0)),
                                      steering_end_gamma=(math.radians(40.0), math.nan)),
                               keep_history=False)
    assert p.get_val("upper_stage:propellant_remaining")[0] == pytest.approx(ref.propellant_remaining, rel=1e-9)
    d = p.compute_totals(of=["upper_stage:propellant_remaining"], wrt=["upper_stage:steering:end_flight_path_angle"])
    g = d["upper_stage:propellant_remaining", "upper_stage:steering:end_flight_path_angle"][0]
    assert np.all(np.isfinite(g)) and abs(g[0]) > 1.0 and g[1] == 0.0  # kg/rad


def test_an_event_the_kernel_cannot_locate_is_an_analysis_error(monkeypatch):
    """The compiled segment reports an event it could not bracket or converge on (its
    ST_ROOT status; with SciPy's solve_ivp this was brentq's RuntimeError, seen in 5 of the
    855 runs of cases/studies/uq_closed_baseline.toml on trial laws of the self-steering
    solve): that is an AnalysisError naming the segment, which the solve backs off from, not
    an error that fails the whole run."""
    from tsto_mdo.trajectory import upper_stage_kernel as usk

    def no_root(par, t0, y0, *args):
        return usk.ST_ROOT, t0, np.array(y0), np.zeros(8), np.zeros(8), np.zeros((8, 8)), None, 0
    monkeypatch.setattr(usk, "fly_segment", no_root)
    with pytest.raises(om.AnalysisError, match="an event of burn 1 could not be located"):
        simulate_upper_stage(inputs())
