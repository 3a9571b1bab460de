"""Wing placement rule: the MAC quarter chord at a case-set station ahead of the base."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tsto_mdo.aero.geometry import case_wing_root_te_to_base
from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.groups.vehicle import build_vehicle_problem
from tsto_mdo.physics.geometry import wing_root_te_to_base
from tsto_mdo.physics.planform import planform_properties

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


def _arm_and_offset(config):
    prob = build_vehicle_problem(config)
    prob.run_model()
    return (float(prob.get_val("first_stage:vertical_tail:arm", units="m")[0]),
            float(prob.get_val("first_stage:fuselage:wing_root_te_to_base", units="m")[0]))


def test_rule_formula_spot_value():
    # MAC quarter chord 2.0 m ahead of the base, c_root 6, x_le(MAC) 2.5, c_MAC 4: TE 2 - 6 + 2.5 + 1 = -0.5 m
    assert wing_root_te_to_base("mac_quarter_chord", 2.0, 6.0, 2.5, 4.0) == pytest.approx(-0.5)
    assert wing_root_te_to_base("root_trailing_edge", 0.7, 6.0, 2.5, 4.0) == pytest.approx(0.7)
    with pytest.raises(ValueError, match="allowed"):
        wing_root_te_to_base("apex", 0.0, 6.0, 2.5, 4.0)


def test_baseline_wing_stays_flush():
    """The baseline's rule puts its own wing exactly where the flush placement did."""
    config = load_case(BASELINE)
    assert abs(case_wing_root_te_to_base(config)) < 1e-12
    arm, offset = _arm_and_offset(config)
    flush = with_overrides(config, {"first_stage.fuselage.wing_position_reference": "root_trailing_edge",
                                    "first_stage.fuselage.wing_position_to_base_m": 0.0})
    arm_flush, offset_flush = _arm_and_offset(flush)
    assert offset == pytest.approx(0.0, abs=1e-12) and offset_flush == 0.0
    assert arm == pytest.approx(arm_flush, abs=1e-12)


@pytest.mark.parametrize("factor, hand_offset", [(1.25, 0.767), (1.5, 1.377)])
def test_rule_reproduces_the_aspect_ratio_studys_hand_offsets(factor, hand_offset):
    """The AR study moved its x1.25 / x1.5 wings forward by hand to hold the MAC quarter chord."""
    config = load_case(BASELINE)
    p = config.first_stage.wing.panels[0]
    s = np.sqrt(factor)
    scaled = with_overrides(config, {"first_stage.wing.panels[0].span_m": p.span_m * s,
                                     "first_stage.wing.panels[0].root_chord_m": p.root_chord_m / s,
                                     "first_stage.wing.panels[0].tip_chord_m": p.tip_chord_m / s})
    assert case_wing_root_te_to_base(scaled) == pytest.approx(hand_offset, abs=1e-3)


@pytest.mark.parametrize("span, root, sweep", [(16.0, 4.1, 59.0), (8.0, 5.8, 42.0), (12.0, 4.5, 50.0),
                                               (8.0, 8.0, 30.0)])
def test_tail_arm_is_held_across_the_design_box(span, root, sweep):
    """Where the flush wing put its quarter chord behind the fin (sweep 42-59 deg, root chord
    4.1-5.8 m), the rule keeps the baseline's tail arm: l_v depends only on the tail."""
    config = load_case(BASELINE)
    arm_base, _ = _arm_and_offset(config)
    tip = 0.25 * root
    box = with_overrides(config, {"first_stage.wing.panels[0].span_m": span,
                                  "first_stage.wing.panels[0].root_chord_m": root,
                                  "first_stage.wing.panels[0].tip_chord_m": tip,
                                  "first_stage.wing.panels[0].le_sweep_deg": sweep})
    arm, offset = _arm_and_offset(box)
    assert arm == pytest.approx(arm_base, rel=1e-9) and arm > 0.0
    pf = planform_properties(np.array([root]), np.array([tip]), np.array([span]), np.radians([sweep]))
    # the MAC quarter chord sits at the case's station
    assert offset + root - pf.x_le_mac - 0.25 * pf.mac == pytest.approx(2.443572756857276, abs=1e-9)


def test_flush_wing_of_the_box_corner_fails_where_the_rule_flies():
    """The fault the rule removes: a flush, swept, short-chord wing behind its fin."""
    import openmdao.api as om
    config = load_case(BASELINE)
    corner = {"first_stage.wing.panels[0].span_m": 16.0, "first_stage.wing.panels[0].root_chord_m": 4.1,
              "first_stage.wing.panels[0].tip_chord_m": 1.0, "first_stage.wing.panels[0].le_sweep_deg": 59.0}
    flush = with_overrides(config, {**corner, "first_stage.fuselage.wing_position_reference": "root_trailing_edge",
                                    "first_stage.fuselage.wing_position_to_base_m": 0.0})
    with pytest.raises(om.AnalysisError, match="not aft of the wing"):
        _arm_and_offset(flush)
    arm, offset = _arm_and_offset(with_overrides(config, corner))
    assert arm > 0.0 and offset > 0.0  # the rule moved the wing forward
