"""The compiled upper-stage segment (tsto_mdo/trajectory/upper_stage_kernel.py) against
SciPy's solve_ivp(method="DOP853") on the same right-hand side, and the coast's Kepler
invariants."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tsto_mdo.constants import R_EARTH
from tsto_mdo.physics.orbits import MU_EQ314
from tsto_mdo.trajectory import upper_stage_kernel as k
from tsto_mdo.trajectory.upper_stage_flight import ATOL, RTOL

# a baseline-like burn 1 (thrust/weight ~0.7 at staging) on a linear-tangent law
Y0 = np.array([R_EARTH + 30e3, 0.01, 2000.0, math.radians(30.0), 60000.0, 0.0, 0.0, 0.0])
LAW = np.array([0.7 * 60000.0 * 9.80665, 20.0, k.MODE_LAW, 0.0, math.radians(40.0), math.radians(5.0), 0.01])
EVENTS = np.array([[k.EV_APSIS, 0, R_EARTH + 400e3, 1, 1],  # apogee reaches the target
                   [k.EV_STATE, 0, R_EARTH, -1, 1],  # ground
                   [k.EV_STATE, 4, 30000.0, -1, 0]], float)  # burnout (recorded, not terminal)


def _scipy(par, y0, t_bound, events):
    def event(j):
        f = lambda t, y: k.event_value(events, j, y)  # noqa: E731
        f.terminal, f.direction = bool(events[j, k.E_TERMINAL]), events[j, k.E_DIR]
        return f
    return solve_ivp(lambda t, y: k.rates_value(par, t, y), (0.0, t_bound), y0, method="DOP853",
                     rtol=RTOL, atol=ATOL, events=[event(j) for j in range(len(events))])


def test_burn_matches_solve_ivp_step_for_step():
    # the same method, step control and event location as SciPy's: the terminal event's time
    # and the state there agree to round-off (measured 1.6e-15 s in 290 s, states <= 3e-14
    # relative), the non-terminal burnout crossing too
    status, t, y, count, t_ev, y_ev, _, nfev = k.fly_segment(LAW, 0.0, Y0, 2000.0, RTOL, ATOL, EVENTS, False)
    ref = _scipy(LAW, Y0, 2000.0, EVENTS)
    assert status == k.ST_EVENT and ref.status == 1
    assert [int(c) for c in count] == [len(te) for te in ref.t_events]
    terminal = next(j for j in range(2) if count[j])
    assert t == pytest.approx(ref.t_events[terminal][0], rel=1e-13)
    np.testing.assert_allclose(y, ref.y[:, -1], rtol=1e-12, atol=1e-9)
    if count[2]:
        assert t_ev[2] == pytest.approx(ref.t_events[2][0], rel=1e-12)
    assert nfev == ref.nfev  # every stage, rejected steps and interpolants counted as SciPy counts


def test_coast_conserves_energy_and_angular_momentum():
    # thrust 0: a Kepler arc in the field mu = g0 R_E^2 of Eq. 3.14; energy and angular
    # momentum are invariants (rtol 1e-10 of the integrator: conserved to ~1e-10 relative)
    coast = np.array([0.0, 0.0, k.MODE_CONST, 0.0, 0.0, 0.0, 0.0])
    y0 = np.array([R_EARTH + 90e3, 0.0, 7500.0, math.radians(3.0), 5000.0, 0.0, 0.0, 0.0])
    apogee = np.array([[k.EV_STATE, 3, 0.0, -1, 1]], float)  # gamma falls through 0
    status, t, y, *_ = k.fly_segment(coast, 0.0, y0, 1e4, RTOL, ATOL, apogee, False)
    assert status == k.ST_EVENT and abs(y[3]) < 1e-12  # ended at the apsis

    def invariants(s):
        return 0.5 * s[2] ** 2 - MU_EQ314 / s[0], s[0] * s[2] * math.cos(s[3])
    (e0, h0), (e1, h1) = invariants(y0), invariants(y)
    assert e1 == pytest.approx(e0, rel=1e-9) and h1 == pytest.approx(h0, rel=1e-9)
    assert y[4] == y0[4]  # no mass flow without thrust


def test_history_interpolant_hits_the_segment_end():
    # the kept steps' interpolants reproduce the state at the segment's end (the last row's
    # interpolant at the terminal time is the state the kernel returned)
    status, t, y, *_, steps, _ = k.fly_segment(LAW, 0.0, Y0, 2000.0, RTOL, ATOL, EVENTS, True)
    ys, alpha = k.history(LAW, steps, np.array([0.0, t]))
    np.testing.assert_allclose(ys[:, 0], Y0, rtol=1e-14)
    np.testing.assert_allclose(ys[:, 1], y, rtol=1e-14)
    # the law's alpha at staging: psi(0) - gamma(0) + 0
    assert alpha[0] == pytest.approx(LAW[k.P_PITCH0] - Y0[3] + (Y0[1] - LAW[k.P_THETA0]), abs=1e-15)
