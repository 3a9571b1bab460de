"""Load-limited return (issue 12): alpha lowered so that n <= the case's limit."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from openmdao.api import AnalysisError

from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.trajectory.first_stage import simulate_first_stage

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"
RETURN_SEGMENTS = ["reentry_1", "reentry_2", "reentry_3", "turn", "boostback", "glideback"]


@pytest.fixture(scope="module")
def inputs():
    return first_stage_inputs_from_case(load_case(BASELINE))


def _fly(inputs, n_max):
    st = dataclasses.replace(inputs.settings, reentry=dataclasses.replace(
        inputs.settings.reentry, max_load_factor=n_max))
    return simulate_first_stage(dataclasses.replace(inputs, settings=st))


@pytest.fixture(scope="module")
def flights(inputs):
    return {n: _fly(inputs, n) for n in (0.0, 20.0, 10.0, 8.0, 6.0)}


@pytest.mark.parametrize("n_max", [20.0, 10.0, 8.0, 6.0])
def test_the_limit_holds_on_the_history(flights, n_max):
    h = flights[n_max].history
    ret = np.isin(h.segment, RETURN_SEGMENTS)
    # the recorded load factor is the guidance's own formula; 1e-3 covers the linear
    # interpolation of n between the table's alpha nodes
    assert h.load_factor[ret].max() <= n_max * (1 + 1e-3)
    assert h.load_factor[ret].max() >= n_max * (1 - 1e-3)  # and it binds


def test_no_limit_is_the_thesis_guidance(flights):
    """No limit: the thesis's pull-out at 40 deg, far above any structural limit. The peak
    load factor is the largest recorded sample of a sharp pull-out (26.7-26.9 g measured on
    two installs), so it is held to 2 %; the heat-flux peak is a located event."""
    assert flights[0.0].ret["max_load_factor"] == pytest.approx(26.9, rel=0.02)
    assert flights[0.0].ret["peak_heat_flux_kW_m2"] == pytest.approx(739.4, rel=1e-3)


def test_a_lower_limit_costs_heat_and_altitude_smoothly(flights):
    """The dive deepens as the limit falls; the floor margin falls monotonically to near zero."""
    order = [0.0, 20.0, 10.0, 8.0, 6.0]
    margin = [flights[n].ret["reentry_floor_margin_km"] for n in order]
    heat = [flights[n].ret["peak_heat_flux_kW_m2"] for n in order]
    assert all(a > b for a, b in zip(margin, margin[1:]))
    assert all(a <= b + 1e-9 for a, b in zip(heat, heat[1:]))
    # 6 g: the pull-out Mach comes at 1.94 km, 26 deg down; the dive bottoms out in the turn
    # ~0.5 km above the runway
    assert 0.0 < margin[-1] < 1.0
    assert flights[6.0].ret["min_reentry_altitude_km"] == pytest.approx(margin[-1], abs=1e-9)


def test_the_dive_bottom_in_the_turn_is_located(flights):
    """At 6 g the re-entry hands over still diving: the margin is the turn's first gamma = 0
    (an event), below every recorded sample of the re-entry and of the turn."""
    h = flights[6.0].history
    turn = h.segment == "turn"
    assert h.gamma[turn][0] < 0.0
    bottom = flights[6.0].ret["min_reentry_altitude_km"] * 1e3
    assert bottom < h.altitude[np.isin(h.segment, ["reentry_1", "turn"])].min() + 1e-6
    assert bottom == pytest.approx(h.altitude[turn].min(), abs=20.0)  # a sample lies near it


LIMITS_DOWN = (8.0, 6.0, 5.5, 5.0, 4.5, 4.0)


@pytest.fixture(scope="module")
def low_flights(inputs):
    """Limits at which the pull-out reaches the runway: flown on through the virtual terrain
    (no AnalysisError), the margin goes negative."""
    return {n: _fly(inputs, n) for n in LIMITS_DOWN + (5.7, 5.8, 5.9)}


def test_a_load_limited_dive_into_the_ground_is_a_negative_margin(low_flights):
    ret = low_flights[4.5].ret
    assert all(math.isfinite(v) for v in ret.values() if isinstance(v, float))
    # measured -3.217 km: the dive bottoms out 3.2 km below the runway altitude
    assert ret["reentry_floor_margin_km"] == pytest.approx(-3.217, abs=0.02)
    assert ret["returns_to_runway"] is False
    assert ret["downrange_at_landing_km"] > 150.0  # "lands" where the return ended
    assert ret["effective_gliding_range_km"] == 0.0  # no glide: the turn ended below the screen


def test_the_margin_falls_monotonically_and_continuously_through_zero(low_flights):
    margin = [low_flights[n].ret["reentry_floor_margin_km"] for n in LIMITS_DOWN]
    assert all(a > b for a, b in zip(margin, margin[1:]))
    assert margin[1] > 0.0 > margin[2]  # feasible at 6 g, into the ground at 5.5 g
    # continuous through the zero crossing: equal 0.1 g steps give near-equal steps in the
    # margin (measured 0.262 / 0.265 km per 0.1 g around 5.8 g, 2.3-2.9 km/g over 4-8 g)
    m57, m58, m59 = (low_flights[n].ret["reentry_floor_margin_km"] for n in (5.7, 5.8, 5.9))
    assert m57 < m58 < 0.0 < m59
    assert (m59 - m58) == pytest.approx(m58 - m57, rel=0.05)
    slopes = [(a - b) / (na - nb) for a, b, na, nb in
              zip(margin, margin[1:], LIMITS_DOWN, LIMITS_DOWN[1:])]
    assert all(2.0 < k < 3.0 for k in slopes)


@pytest.mark.parametrize("n_max", [5.5, 4.5, 4.0])
def test_the_limit_holds_below_the_runway_too(low_flights, n_max):
    """The located alpha of the load limit (linear between the table's nodes) keeps the load
    factor at the cap through the virtual terrain of the re-entry and the turn."""
    h = low_flights[n_max].history
    ret = np.isin(h.segment, RETURN_SEGMENTS)
    assert h.altitude[ret].min() < 0.0  # the dive did go below the runway
    assert h.load_factor[ret].max() <= n_max * (1 + 1e-3)
    assert h.load_factor[ret].max() >= n_max * (1 - 1e-3)


def test_the_summary_reports_the_negative_margin_as_a_failed_constraint(low_flights):
    from tsto_mdo.reporting.mission_summary import constraint_table
    cfg = with_overrides(load_case(BASELINE), {"trajectory.reentry.max_load_factor": 4.5})
    rows = constraint_table({"return": low_flights[4.5].ret}, cfg)
    row = next(r for r in rows if r["name"].startswith("re-entry floor margin"))
    assert row["passed"] is False and row["margin"] == pytest.approx(-3.217, abs=0.02)
    rows8 = constraint_table({"return": low_flights[8.0].ret}, cfg)
    assert next(r for r in rows8 if r["name"].startswith("re-entry floor margin"))["passed"]
    # no load limit, no floor, margin > 0: no row (the thesis's guidance is unconstrained)
    assert not any(r["name"].startswith("re-entry floor")
                   for r in constraint_table({"return": low_flights[8.0].ret}, load_case(BASELINE)))


def test_an_impossible_return_still_raises(inputs):
    """The virtual terrain does not hide a flight that cannot be completed: a turn that cannot
    reach its heading within its time cap is an AnalysisError naming the segment."""
    st = dataclasses.replace(inputs.settings,
                             reentry=dataclasses.replace(inputs.settings.reentry, max_load_factor=4.5),
                             time_caps=dataclasses.replace(inputs.settings.time_caps, turn_s=5.0))
    with pytest.raises(AnalysisError, match="segment 'turn'.*time cap"):
        simulate_first_stage(dataclasses.replace(inputs, settings=st))
