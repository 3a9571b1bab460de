"""The study cases of reports/uncertainty.md: the alternative wing is studied under the very
distributions of cases/uq_baseline.toml, and the closed-baseline study is a closed design of
the same distributions flown as the closure flies it (tsto close's self-steering upper stage)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

from tsto_mdo.case import load_case

CASES = Path(__file__).resolve().parents[1] / "cases"


def test_the_alternative_wing_study_has_the_baseline_study_s_distributions():
    base = load_case(CASES / "uq_baseline.toml").uncertainty.parameters
    alt = load_case(CASES / "studies" / "reliability_alternative_wing.toml")
    assert [dataclasses.asdict(p) for p in alt.uncertainty.parameters] == [dataclasses.asdict(p) for p in base]
    # and it is the alternative wing (two panels, thesis section 5.1), not the baseline's
    assert len(alt.first_stage.wing.panels) == 2
    assert alt.first_stage.wing.panels[0].root_chord_m == 7.0


def test_the_study_cases_fly_the_closure_s_upper_stage():
    for name in ("uq_closed_baseline", "reliability_baseline", "reliability_alternative_wing"):
        cfg = load_case(CASES / "studies" / f"{name}.toml")
        assert cfg.upper_stage.guidance == "optimal" and cfg.upper_stage.steering == ()
        assert len(cfg.uncertainty.parameters) == 11
