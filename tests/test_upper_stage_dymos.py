"""Dymos optimal-control reference of the upper stage: against the step profile,
budget identities, orbit, coast floor, convergence failures."""
import math

import numpy as np
import openmdao.api as om
import pytest

pytest.importorskip("dymos")

from test_upper_stage import THRUST, inputs  # the thesis staging state, Table 4.1

from tsto_mdo.constants import R_EARTH
from tsto_mdo.physics.orbits import MU_EQ314, InPlaneState
from tsto_mdo.trajectory import upper_stage_dymos as usd
from tsto_mdo.trajectory.losses import tsiolkovsky_delta_v
from tsto_mdo.trajectory.states import StagingState
from tsto_mdo.trajectory.upper_stage import simulate_upper_stage

PROPELLANT = 6000.0
# With IPOPT (cyipopt, the `opt` extra) a coarse solve takes 10-20 s; SciPy's SLSQP fallback
# (dense) takes minutes, so without IPOPT the solve tests move to the slow suite.
needs_solve = pytest.mark.slow if not usd.ipopt_available() else (lambda test: test)


@pytest.fixture(scope="module")
def steps():
    return simulate_upper_stage(inputs(), keep_history=False)


@pytest.fixture(scope="module")
def coarse():
    """One coarse-grid solve from the thesis staging state (about 10-20 s)."""
    return usd.simulate_upper_stage_dymos(inputs(), grid=usd.COARSE_GRID, verify=True)


def used(res):
    return PROPELLANT - res.propellant_remaining


def test_ode_partials_match_finite_differences():
    nn = 6
    p = om.Problem(reports=False)
    p.model.add_subsystem("ode", usd.UpperStageODE(num_nodes=nn), promotes=["*"])
    p.setup()
    rng = np.random.default_rng(1)
    p.set_val("r", R_EARTH + 8e4 + 6e5 * rng.random(nn))
    p.set_val("V", 1500.0 + 6000.0 * rng.random(nn))
    p.set_val("gamma", rng.uniform(-0.5, 1.5, nn))
    p.set_val("m", 600.0 + 6000.0 * rng.random(nn))
    p.set_val("alpha", rng.uniform(-1.0, 1.0, nn))
    p.set_val("thrust", 39.8e3)
    p.set_val("mass_flow", 12.0)
    p.run_model()
    # V_dot = ideal - steering - gravity loss rates, the identity of losses.py
    assert p.get_val("V_dot") == pytest.approx(
        39.8e3 * np.cos(p.get_val("alpha")) / p.get_val("m")
        - 9.80665 * (R_EARTH / p.get_val("r")) ** 2 * np.sin(p.get_val("gamma")), rel=1e-12)
    data = p.check_partials(method="fd", form="central", step=1e-7, step_calc="rel", out_stream=None)
    for key, d in data["ode"].items():
        assert d["abs error"].forward <= 1e-6 * max(d["magnitude"].fd, 1e-12), key


@needs_solve
def test_dymos_uses_no_more_propellant_than_the_steps(coarse, steps):
    """Optimal over a richer steering: never worse than the steps. The saving is real
    (the steps cut off climbing; the optimum coasts round a perigee on the 80 km floor)
    but bounded: at most the propellant the steps' gravity + steering losses cost."""
    assert coarse.reached and steps.reached
    assert used(coarse) <= used(steps)
    assert used(steps) - used(coarse) > 5.0
    b = steps.budget
    m0 = PROPELLANT + 308.0 + 250.0
    # propellant a loss-free flight of the steps' flight velocity would need (Eq. 3.15 inverted)
    lossless = m0 * (1.0 - math.exp(-b.flight_velocity / (THRUST.isp_vac * 9.80665)))
    assert used(coarse) > lossless


@needs_solve
def test_dymos_budget_identities(coarse):
    b = coarse.budget
    assert b.total == pytest.approx(b.flight_velocity + b.gravity_loss + b.steering_loss, rel=1e-3)
    assert abs(b.closure_error) < 1e-6
    m0 = PROPELLANT + 308.0 + 250.0
    assert b.total == pytest.approx(float(tsiolkovsky_delta_v(THRUST.isp_vac, m0, m0 - used(coarse))),
                                    rel=1e-3)
    assert b.total == pytest.approx(coarse.ideal_delta_v_rocket, rel=1e-3)
    assert b.steering_loss > 0.0 and b.gravity_loss > 0.0
    # constant mass flow over the two burns
    assert used(coarse) == pytest.approx(THRUST.mass_flow * (coarse.burn1_duration + coarse.burn2_duration),
                                         rel=1e-9)
    # flight velocity = circular speed at 600 km - inertial staging speed
    assert b.flight_velocity == pytest.approx(
        math.sqrt(MU_EQ314 / (R_EARTH + 600e3)) - coarse.initial_state.velocity, abs=1e-3)


@needs_solve
def test_a_second_solve_of_the_grid_reuses_its_total_coloring(coarse):
    """The total coloring OpenMDAO computed for the coarse grid (saved to the driver's coloring
    file, read back) is kept for the process; the next solve of that grid takes it as a fixed
    coloring and finds the same optimum in as many iterations (a second IPOPT solve once
    stopped: "Driver 'IPOPT' does not support simultaneous derivatives")."""
    from openmdao.utils.coloring import Coloring
    coloring = usd._COLORINGS[(tuple(usd.COARSE_GRID), coarse.solver)]
    assert isinstance(coloring, Coloring)
    # the point of it: far fewer linear solves per Jacobian than design variables (measured 15 of 503)
    assert coloring.total_solves() < coloring.get_dense_sparsity().shape[1] / 10
    again = usd.simulate_upper_stage_dymos(inputs(), grid=usd.COARSE_GRID, keep_history=False)
    assert used(again) == pytest.approx(used(coarse), abs=1e-3)
    assert again.info["iterations"] == coarse.info["iterations"]


@needs_solve
def test_dymos_orbit_floor_and_history(coarse):
    assert coarse.apogee_altitude == pytest.approx(600e3, abs=1e3)
    assert coarse.perigee_altitude == pytest.approx(600e3, abs=1e3)
    assert coarse.min_altitude >= 80e3 - 1.0
    # the optimum's structure: cut-off slightly descending, perigee on the floor (it binds)
    assert coarse.min_altitude == pytest.approx(80e3, abs=100.0)
    assert math.radians(-5.0) < coarse.cutoff_flight_path_angle < 0.0
    assert coarse.info["simulated_min_coast_altitude"] > 80e3 - 1e3
    # the steering re-integrated from staging (Dymos simulate, chained) reaches nearly the same
    # orbit: the transcription error of the coarse grid is 3.5 km in apogee, 0.5 km in perigee
    assert coarse.info["simulated_apogee_altitude"] == pytest.approx(600e3, abs=5e3)
    assert coarse.info["simulated_perigee_altitude"] == pytest.approx(600e3, abs=1e3)
    assert coarse.solver in ("IPOPT (cyipopt)", "SLSQP (ScipyOptimizeDriver)")
    h = coarse.history
    assert h.segments == ["burn 1", "coast", "burn 2"]
    assert h.time[0] == pytest.approx(170.0)
    assert h.altitude[0] == pytest.approx(80e3)
    # phases meet to the optimizer's tolerance on the time linkage
    assert np.all(np.diff(h.time) >= -1e-3)
    assert h.time[-1] - h.time[0] == pytest.approx(
        coarse.burn1_duration + coarse.coast_duration + coarse.burn2_duration, abs=1e-2)
    assert np.all(h.alpha[h.segment == "coast"] == 0.0)
    assert np.all(np.abs(h.alpha) <= 0.5 * math.pi + 1e-9)


def test_no_convergence_raises_analysis_error(monkeypatch):
    monkeypatch.setattr(usd, "MAX_ITER", 2)
    with pytest.raises(om.AnalysisError, match="did not converge"):
        usd.simulate_upper_stage_dymos(inputs(), keep_history=False, grid=(4, 8, 2))


def test_no_flyable_guess_raises_analysis_error():
    """Thrust/weight 0.47 at 88 deg and 1500 m/s: no step profile of the guess grid
    flies to orbit (each hits the ground or falls below the coast floor), and the error
    says so with the last reason."""
    st = StagingState(170.0, 80e3, 1500.0, math.radians(88.0), 25e3)
    with pytest.raises(om.AnalysisError, match=r"no initial guess: none of the 12 .*\(the last: upper stage .*\)"):
        usd.simulate_upper_stage_dymos(inputs(propellant=8000.0, staging=st), keep_history=False)


def test_below_ground_raises_analysis_error():
    st = InPlaneState(radius=R_EARTH - 10.0, range_angle=0.0, velocity=1800.0, flight_path_angle=1.3)
    with pytest.raises(om.AnalysisError, match="below the ground"):
        usd.fly_dymos(st, 6558.0, 558.0, THRUST, 600e3)


@pytest.mark.slow
def test_default_grid_agrees_with_coarse_and_flies_to_orbit(coarse, steps):
    """Grid convergence of the reference: the default grid within 1 kg of the coarse one,
    and its steering, re-integrated from staging, reaches the orbit within 1 km
    (measured: 0.2 km apogee, 0.02 km perigee)."""
    fine = usd.simulate_upper_stage_dymos(inputs(), keep_history=False, verify=True)
    assert used(fine) == pytest.approx(used(coarse), abs=1.0)
    assert fine.reached and used(fine) <= used(steps)
    assert fine.info["simulated_apogee_altitude"] == pytest.approx(600e3, abs=1e3)
    assert fine.info["simulated_perigee_altitude"] == pytest.approx(600e3, abs=1e3)
