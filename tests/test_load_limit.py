"""Load-limited return (issue 12): alpha lowered so that n <= the case's limit."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tsto_mdo.case import load_case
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
    assert 0.0 < margin[-1] < 5.0  # 6 g: the pull-out bottoms out ~2 km above the runway
    assert flights[6.0].ret["min_reentry_altitude_km"] == pytest.approx(margin[-1], abs=1e-9)
