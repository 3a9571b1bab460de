"""`tsto close --reliability P` (tsto_mdo.uq.reliability) without the model: the shift rule
against the quantiles it is built on, and the closure/assessment loop on a design whose
margins sit on their shifted bounds with a known scatter (so the shift it must find is the
scatter's quantile, a number the loop can miss)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

pytest.importorskip("SALib")

from tsto_mdo.case import load_case, with_overrides  # noqa: E402
from tsto_mdo.cli import main as cli_main  # noqa: E402
from tsto_mdo.uq.analysis import probability  # noqa: E402
from tsto_mdo.uq.reliability import aim, close_reliable, next_shifts, shifted_constraints  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / "cases" / "baseline.toml"
DOWN, PROP = "return.downrange_at_landing_km", "upper_stage.propellant_remaining_kg"


def test_next_shifts_moves_each_margin_to_its_bonferroni_quantile():
    rng = np.random.default_rng(0)
    down, prop = rng.normal(5.0, 10.0, 4000), rng.normal(-3.0, 20.0, 4000)
    new = next_shifts({DOWN: 1.0, PROP: 2.0}, {DOWN: down, PROP: prop}, target=0.9)
    # the aim: 0.9 + 1.96 sqrt(0.9 x 0.1 / 4000) = 0.9093; two margins: each at 1 - (1 - aim) / 2;
    # the samples moved by the new shift pass at that share
    a = 0.9 + 1.96 * np.sqrt(0.09 / 4000)
    assert aim(0.9, 4000) == pytest.approx(a, rel=1e-12)
    level = 1.0 - (1.0 - a) / 2.0
    assert (down - (new[DOWN] - 1.0) <= 0.0).mean() == pytest.approx(level, abs=1.0 / 4000)
    assert (prop + (new[PROP] - 2.0) >= 0.0).mean() == pytest.approx(level, abs=1.0 / 4000)
    assert new[DOWN] - 1.0 == pytest.approx(5.0 + 10.0 * stats.norm.ppf(level), rel=0.05)
    # a margin already inside at that level is not moved
    assert next_shifts({DOWN: 3.0}, {DOWN: np.full(10, -1.0)}, 0.9)[DOWN] == 3.0


def test_shifted_constraints_replace_the_closure_margins():
    cfg = load_case(BASELINE)
    cons = {c["name"]: c for c in shifted_constraints(cfg, {DOWN: 4.0, PROP: 25.0})}
    assert cons[DOWN]["upper"] == -4.0 and cons[DOWN]["lower"] == "none"
    assert cons[PROP]["lower"] == 25.0 and cons[PROP]["upper"] == "none"
    with_overrides(cfg, {"optimize.constraints": list(cons.values())})  # a valid case


def _bound(design, name):
    """The shifted bound of a margin in a round's case; none set (round 0): the closure's own 0."""
    c = {c.name: c for c in design.optimize.constraints}.get(name)
    if c is None:
        return 0.0
    return -float(c.upper) if name == DOWN else float(c.lower)


def test_the_loop_finds_the_shift_of_the_target_and_verifies_it(tmp_path):
    """Fake closure: the closed design lands exactly on its shifted bounds (downrange = -s,
    propellant = s_p); fake assessment: margins scatter N(0, 5 km) and N(0, 8 kg) around that.
    P = 0.9 over two margins of 2000 samples aims at 0.9131 (aim), each shift at the
    1 - (1 - 0.9131) / 2 = 0.9566 quantile of its scatter."""
    cfg = with_overrides(load_case(BASELINE), {"uncertainty.samples": 2000, "uncertainty.parameters": [
        {"name": "uncertainty.cd0_subsonic", "distribution": "uniform", "lower": 0.9, "upper": 1.1}]})
    seeds, posed = [], []

    def closer(c, out):
        posed.append(c.optimize.constraints)
        return "closed", 0.9 + 1e-3 * _bound(c, DOWN), c

    def assessor(design, out, seed):
        seeds.append(seed)
        rng = np.random.default_rng(seed)
        down = -_bound(design, DOWN) + rng.normal(0.0, 5.0, 2000)
        prop = _bound(design, PROP) + rng.normal(0.0, 8.0, 2000)
        return probability((down <= 0) & (prop >= 0), 0.95), {DOWN: down, PROP: prop}

    res = close_reliable(cfg, tmp_path, 0.9, closer=closer, assessor=assessor)
    assert res.status == "verified" and len(res.rounds) == 2
    assert res.rounds[0]["success"]["probability"] < 0.5  # closed at the bounds: about 1/4
    # round 0 is the case's own closure (no constraints posed: tsto close's reduced space applies)
    assert posed[0] == () and {c.name for c in posed[1]} == {DOWN, PROP}
    s = res.rounds[1]["shifts"]
    level = 1.0 - (1.0 - aim(0.9, 2000)) / 2.0
    assert s[DOWN] == pytest.approx(5.0 * stats.norm.ppf(level), rel=0.05)
    assert s[PROP] == pytest.approx(8.0 * stats.norm.ppf(level), rel=0.05)
    assert res.verification["probability"] >= 0.9 and len(set(seeds)) == 2  # a fresh sample
    assert (tmp_path / "reliability.json").is_file() and res.design_case.is_file()
    assert (tmp_path / "reliability_rounds.png").is_file()


def test_reliability_outside_0_1_is_exit_2(tmp_path, capsys):
    assert cli_main(["close", str(BASELINE), "--reliability", "1.5", "--out", str(tmp_path)]) == 2
    assert "--reliability 1.5" in capsys.readouterr().err


def test_a_closure_off_its_shifted_bounds_is_not_closed():
    """Seen on the baseline at P = 0.9 (reports/uncertainty.md): the round-1 closure ended on
    the runway and in orbit but 96.5 km and 203.6 kg short of its shifted bounds (scaled worst
    violation 20.36, the optimizer's tolerance 1e-4), and the closure said "closed" (its
    feasibility is the summary's constraint table): the loop must not keep that design."""
    from types import SimpleNamespace

    from tsto_mdo.uq.reliability import closure_status

    def result(status, violation):
        return SimpleNamespace(status=status, worst_violation=violation, optimization=SimpleNamespace(
            summary={"optimization": {"feasibility_tolerance": 1e-4}}))
    assert closure_status(result("closed", 20.363815545473322)) == "cannot close"
    assert closure_status(result("closed", 5e-5)) == "closed"
    assert closure_status(result("not converged", 20.0)) == "not converged"
