"""Free parameters of the first-stage ascent law (issue 12, thesis 6.2 "First stage trajectory design")."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from tsto_mdo.case import load_case
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.trajectory.first_stage import simulate_first_stage

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


@pytest.fixture(scope="module")
def inputs():
    return first_stage_inputs_from_case(load_case(BASELINE))


def _fly(inputs, delay=0.0, extra=0.0):
    st = dataclasses.replace(inputs.settings, ascent=dataclasses.replace(
        inputs.settings.ascent, pullup_delay_s=delay, pullup_extra_aoa_deg=extra))
    return simulate_first_stage(dataclasses.replace(inputs, settings=st))


def test_thesis_law_is_the_default(inputs):
    assert inputs.settings.ascent.pullup_delay_s == 0.0
    assert inputs.settings.ascent.pullup_extra_aoa_deg == 0.0
    assert "ascent_accelerate" not in set(_fly(inputs).history.segment)


def test_pull_up_delay_holds_gamma_then_pulls_up(inputs):
    res = _fly(inputs, delay=20.0)
    h = res.history
    seg = h.segment == "ascent_accelerate"
    assert seg.sum() > 3
    assert np.ptp(h.gamma[seg]) < math.radians(0.05)  # flight-path angle held
    assert h.time[seg][-1] - h.time[seg][0] == pytest.approx(20.0, abs=1e-6)
    # a later pull-up trades gravity loss for aerodynamic loss; total delta-V is Tsiolkovsky's
    base = _fly(inputs)
    assert res.delta_v.gravity_loss < base.delta_v.gravity_loss - 5.0
    assert res.delta_v.aerodynamic_loss > base.delta_v.aerodynamic_loss + 5.0
    assert res.delta_v.total == pytest.approx(base.delta_v.total, rel=1e-9)
    d = res.delta_v
    assert d.flight_velocity + d.gravity_loss + d.aerodynamic_loss + d.pressure_loss + d.steering_loss \
        + d.other_loss == pytest.approx(d.total, rel=1e-4)


def test_longer_delay_lower_gravity_loss(inputs):
    """Measured: 20 / 40 s of delay save 13 / 140 m/s of gravity loss for 12 / 128 m/s more
    drag loss. The first ~10 s change nothing: at low speed the climb law sits on its
    gamma-hold floor anyway, so holding gamma there is what it flies regardless."""
    g = {d: _fly(inputs, delay=d).delta_v.gravity_loss for d in (0.0, 5.0, 20.0, 30.0, 40.0)}
    assert g[5.0] == pytest.approx(g[0.0], rel=1e-6)
    assert g[0.0] > g[20.0] > g[30.0] > g[40.0]


def test_extra_pull_up_alpha_is_continuous_at_zero(inputs):
    """The law is continuous in its parameter (no jump at 0): staging speed moves by O(step).

    Its one-sided slopes differ (-4.3 against -7.0 m/s per deg, measured): alpha of max L/D
    sits on a node of the table's 1-deg alpha grid, where the piecewise-linear C_D(alpha)
    changes slope; a finer alpha grid ([aero] alpha_step_deg) shrinks the kink.
    """
    v = {e: _fly(inputs, extra=e).staging.velocity for e in (-0.1, -0.01, 0.0, 0.01, 0.1)}
    assert abs(v[0.01] - v[0.0]) < 0.1 and abs(v[-0.01] - v[0.0]) < 0.1
    assert v[-0.1] > v[-0.01] > v[0.0] > v[0.01] > v[0.1]  # a faster pull-up stages slower
