"""`tsto uq` machinery without the mission model: Sobol indices against the Ishigami
function's analytic values, the distributions against scipy's own moments, the Wilson
interval against its closed form, the success probability against a count of successful
samples (two code paths), Saltelli's row layout, the plan's round trip through its DOE case
file, and bad [[uncertainty.parameters]] refused with exit 2."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

pytest.importorskip("SALib")

from tsto_mdo.case import CaseError, load_case, with_overrides  # noqa: E402
from tsto_mdo.cli import main as cli_main  # noqa: E402
from tsto_mdo.uq import analysis, distributions  # noqa: E402
from tsto_mdo.uq.sampling import make_uq_plan, unit_sample  # noqa: E402
from tsto_mdo.uq.study import _row_ids, plan_config, summarise, write_samples  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / "cases" / "baseline.toml"

# Ishigami & Homma 1990, a = 7, b = 0.1, x_i uniform on [-pi, pi]; analytic indices as tabulated
# in Saltelli et al. 2008 (Global Sensitivity Analysis: The Primer, Wiley), section 4.6
ISHIGAMI_S1 = (0.3139, 0.4424, 0.0)
ISHIGAMI_ST = (0.5576, 0.4424, 0.2437)


def _ishigami(u):
    x = -np.pi + 2.0 * np.pi * u
    return np.sin(x[:, 0]) + 7.0 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_sobol_indices_of_the_ishigami_function_within_their_bootstrap_interval():
    u = unit_sample("sobol", 3, 2048, seed=1)
    assert u.shape == (2048 * 5, 3)  # Saltelli: N (D + 2) rows without second-order indices
    idx = analysis.sobol_indices(_ishigami(u), ["x1", "x2", "x3"], level=0.95, seed=1)
    for j, name in enumerate(("x1", "x2", "x3")):
        for key, exact in (("S1", ISHIGAMI_S1[j]), ("ST", ISHIGAMI_ST[j])):
            conf = idx[name][key + "_conf"]
            assert 0.0 < conf < 0.07, (name, key, conf)  # an interval narrow enough to test against
            assert abs(idx[name][key] - exact) <= conf, (name, key, idx[name][key], exact, conf)


def test_saltelli_blocks_are_a_ab_b_and_the_probability_rows_are_a_and_b():
    """The layout the probabilities rely on: in each block of D + 2 rows, row j + 1 is A with
    column j taken from B (SALib's sobol.sample without second order)."""
    d = 3
    u = unit_sample("sobol", d, 8, seed=2)
    for k in range(8):
        a, b = u[k * (d + 2)], u[k * (d + 2) + d + 1]
        for j in range(d):
            expect = a.copy()
            expect[j] = b[j]
            np.testing.assert_array_equal(u[k * (d + 2) + 1 + j], expect)
    cfg = _config(method="sobol", samples=4, params=[_uniform("uncertainty.cd0_subsonic", 0.9, 1.1)])
    plan = make_uq_plan(cfg)
    rows = plan.probability_rows()
    assert len(rows) == 2 * 4 and rows[0] == plan.first_sample and rows[1] == plan.first_sample + 2


def _uniform(name, lo, hi):
    return {"name": name, "distribution": "uniform", "lower": lo, "upper": hi}


def _config(method="monte_carlo", samples=20, seed=0, params=()):
    return with_overrides(load_case(BASELINE), {"uncertainty.method": method, "uncertainty.samples": samples,
                                                "uncertainty.seed": seed, "uncertainty.parameters": list(params)})


@pytest.mark.parametrize("entry, scipy_law, lo, hi", [
    ({"distribution": "normal", "mean": 1.04, "std": 0.33, "lower": 0.5, "upper": 2.0}, stats.norm(1.04, 0.33), 0.5, 2.0),
    ({"distribution": "normal", "mean": 1.0, "std": 2.0}, stats.norm(1.0, 2.0), 0.1, 5.0),  # the key range
    ({"distribution": "lognormal", "median": 1.0, "log_std": 0.3, "lower": 0.6, "upper": 1.8},
     stats.lognorm(s=0.3, scale=1.0), 0.6, 1.8),
    ({"distribution": "triangular", "lower": 1.0, "mode": 1.26, "upper": 2.31},
     stats.triang(c=0.26 / 1.31, loc=1.0, scale=1.31), 1.0, 2.31),
])
def test_distribution_samples_have_the_truncated_law_moments(entry, scipy_law, lo, hi):
    """Mean and std of 40000 Monte Carlo values against the truncated law's moments,
    integrated by scipy (a second path: quad on the pdf, not the inverse CDF)."""
    from scipy.integrate import quad
    cfg = _config(samples=40000, seed=5, params=[{"name": "uncertainty.cd0_subsonic", **entry}])
    p = cfg.uncertainty.parameters[0]
    x = distributions.to_values([p], unit_sample("monte_carlo", 1, 40000, seed=5))[:, 0]
    mass = scipy_law.cdf(hi) - scipy_law.cdf(lo)
    m1 = quad(lambda t: t * scipy_law.pdf(t), lo, hi)[0] / mass
    m2 = quad(lambda t: t * t * scipy_law.pdf(t), lo, hi)[0] / mass
    sd = math.sqrt(m2 - m1 ** 2)
    assert x.min() >= lo and x.max() <= hi
    assert abs(x.mean() - m1) < 4 * sd / math.sqrt(x.size)
    assert x.std() == pytest.approx(sd, rel=0.03)


def test_wilson_interval_matches_its_closed_form():
    """Wilson 1927, JASA 22:209: (p + z^2/2n +/- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)."""
    for k, n in ((0, 10), (7, 20), (95, 100)):
        z = stats.norm.ppf(0.975)
        p = k / n
        centre, half = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        lo, hi = analysis.wilson_interval(k, n, 0.95)
        assert lo == pytest.approx((centre - half) / (1 + z * z / n), abs=1e-12)
        assert hi == pytest.approx((centre + half) / (1 + z * z / n), rel=1e-12)


def _synthetic_rows(plan, rng):
    """A DOE row per plan row with random outputs around the pass/fail limits, some failed."""
    rows = []
    for i in range(len(plan.values)):
        failed = rng.random() < 0.1
        rows.append({"status": "failed" if failed else "ok", "message": "AnalysisError: x" if failed else "",
                     "return.downrange_at_landing_km": rng.normal(0.0, 5.0),
                     "return.reentry_floor_margin_km": 20.0,
                     "upper_stage.propellant_remaining_kg": rng.normal(10.0, 20.0),
                     "upper_stage.orbit.reached": float(rng.random() < 0.9),
                     "upper_stage.coast_floor_margin_km": rng.normal(5.0, 10.0)})
    return rows


def test_success_probability_equals_the_count_of_successful_samples(tmp_path):
    cfg = _config(samples=300, params=[_uniform("uncertainty.cd0_subsonic", 0.9, 1.1)])
    plan = make_uq_plan(cfg)
    rows = _synthetic_rows(plan, np.random.default_rng(11))
    s = summarise(cfg, plan, rows)["success"]
    # the count, by hand from the margins (the rules of the summary's constraint table)
    count = sum(1 for i in plan.sample_rows() if rows[i]["status"] == "ok"
                and rows[i]["return.downrange_at_landing_km"] <= 0.0
                and rows[i]["upper_stage.propellant_remaining_kg"] >= 0.0
                and rows[i]["upper_stage.orbit.reached"] == 1.0
                and rows[i]["upper_stage.coast_floor_margin_km"] >= -1e-6)
    assert 0 < count < 300 and s["samples"] == 300
    assert s["count"] == count and s["probability"] == count / 300
    assert s["interval"][0] < count / 300 < s["interval"][1]
    # and the per-sample file says the same
    path = write_samples(tmp_path / "s.csv", plan, rows, cfg)
    with path.open() as fh:
        csv_rows = [r for r in csv.DictReader(fh) if r["label"].startswith("monte_carlo")]
    assert sum(int(r["success"]) for r in csv_rows) == count


def test_rows_not_run_are_left_out_of_the_probability():
    cfg = _config(samples=50, params=[_uniform("uncertainty.cd0_subsonic", 0.9, 1.1)])
    plan = make_uq_plan(cfg)
    rows = _synthetic_rows(plan, np.random.default_rng(3))
    for i in plan.sample_rows()[:20]:
        rows[i] = {"status": "missing"}
    assert summarise(cfg, plan, rows)["success"]["samples"] == 30


def test_the_plan_file_round_trip_keeps_every_value_and_case_id(tmp_path):
    """Resume depends on it: the DOE case file written and read back gives the same rows
    and the same case ids as the plan in memory."""
    from tsto_mdo.case import dump_case
    from tsto_mdo.drivers.doe_plan import make_plan
    cfg = _config(method="sobol", samples=4, seed=9, params=[
        _uniform("uncertainty.cd0_subsonic", 0.9, 1.1),
        {"name": "first_stage.engine.thrust_quality_factor", "distribution": "normal", "mean": 0.93, "std": 0.03}])
    plan = make_uq_plan(cfg)
    path = tmp_path / "plan.toml"
    path.write_text(dump_case(plan_config(cfg, plan)))
    back = load_case(path)
    planned = make_plan(back)
    assert len(planned) == len(plan.values) == 1 + 4 + 4 * 4
    assert [p.case_id for p in planned] == _row_ids(back, plan)
    np.testing.assert_array_equal([[p.factors[n] for n in plan.names] for p in planned], plan.values)


@pytest.mark.parametrize("entry, words", [
    ({"name": "uncertainty.cd0_subsonic", "distribution": "gaussian", "mean": 1.0, "std": 0.1},
     ["uncertainty.parameters[0].distribution", "'uniform', 'triangular', 'normal', 'lognormal'"]),
    ({"name": "uncertainty.cd0_subsonic", "distribution": "normal", "mean": 1.0},
     ["uncertainty.parameters[0].std", "needs mean, std"]),
    ({"name": "uncertainty.cd0_subsonic", "distribution": "uniform", "lower": 1.2, "upper": 1.1},
     ["uncertainty.parameters[0]", "lower < upper"]),
    ({"name": "uncertainty.cd0_subsonic", "distribution": "uniform", "lower": 0.01, "upper": 1.1},
     ["uncertainty.parameters[0].lower", "[0.1, 5.0]"]),
    ({"name": "uncertainty.cd0_subsonic", "distribution": "triangular", "lower": 0.9, "mode": 1.5, "upper": 1.1},
     ["uncertainty.parameters[0].mode", "outside the allowed range"]),
    ({"name": "uncertainty.cd0_subsonic", "distribution": "uniform", "lower": 0.9, "upper": 1.1, "std": 0.1},
     ["uncertainty.parameters[0].std", "not a parameter of distribution 'uniform'"]),
    ({"name": "mission.payload_mass_kg", "distribution": "uniform", "lower": 0.9, "upper": 1.1},
     ["uncertainty.parameters[0].name", "allowed values are 'uncertainty.first_stage_dry_mass'"]),
])
def test_a_bad_parameter_is_exit_2_naming_the_key(tmp_path, capsys, entry, words):
    lines = [f'extends = "{BASELINE}"', "[[uncertainty.parameters]]"]
    lines += [f"{k} = {v!r}".replace("'", '"') for k, v in entry.items()]
    case = tmp_path / "bad.toml"
    case.write_text("\n".join(lines) + "\n")
    assert cli_main(["uq", str(case), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1
    for w in words:
        assert w in err, err
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_a_case_without_parameters_is_exit_2(tmp_path, capsys):
    assert cli_main(["uq", str(BASELINE), "--out", str(tmp_path / "out")]) == 2
    assert "uncertainty.parameters" in capsys.readouterr().err


def test_the_shipped_study_loads_and_covers_every_multiplier():
    from tsto_mdo.case import UQ_KEYS
    cfg = load_case(ROOT / "cases" / "uq_baseline.toml")
    assert sorted(p.name for p in cfg.uncertainty.parameters) == sorted(UQ_KEYS)
    with pytest.raises(CaseError, match="given twice"):
        with_overrides(cfg, {"uncertainty.parameters": [_uniform("uncertainty.base_drag", 0.9, 1.1)] * 2})


def test_the_study_s_sobol_indices_belong_to_their_parameters():
    """Synthetic records y = 3 a + b of two uniform parameters of equal width through the
    whole summary path (plan rows -> records -> indices): analytic S1 = ST = 0.9 and 0.1
    (variance shares of a linear function, 9 : 1), so swapped columns would fail."""
    cfg = _config(method="sobol", samples=512, seed=3, params=[
        _uniform("uncertainty.cd0_subsonic", 0.9, 1.1), _uniform("uncertainty.base_drag", 0.9, 1.1)])
    plan = make_uq_plan(cfg)
    rows = [{"status": "ok", "return.downrange_at_landing_km": 3.0 * a + b, "return.reentry_floor_margin_km": 1.0,
             "upper_stage.propellant_remaining_kg": 1.0, "upper_stage.orbit.reached": 1.0,
             "upper_stage.coast_floor_margin_km": 1.0} for a, b in plan.values]
    sob = summarise(cfg, plan, rows)["sobol"]
    idx = sob["return.downrange_at_landing_km"]["indices"]
    for name, exact in (("uncertainty.cd0_subsonic", 0.9), ("uncertainty.base_drag", 0.1)):
        for key in ("S1", "ST"):
            assert abs(idx[name][key] - exact) <= max(idx[name][key + "_conf"], 0.01), (name, key, idx[name])
    # an output that never changes has no indices, and says why
    assert sob["upper_stage.propellant_remaining_kg"]["indices"] is None
    assert "same value" in sob["upper_stage.propellant_remaining_kg"]["reason"]


def test_a_plan_without_one_at_a_time_rows_keeps_the_same_sample():
    cfg = _config(samples=6, seed=2, params=[_uniform("uncertainty.cd0_subsonic", 0.9, 1.1),
                                             _uniform("uncertainty.base_drag", 0.8, 1.2)])
    full, short = make_uq_plan(cfg), make_uq_plan(cfg, one_at_a_time=False)
    assert full.first_sample == 5 and short.first_sample == 1 and len(short.values) == 7
    np.testing.assert_array_equal(short.values[short.sample_rows()], full.values[full.sample_rows()])
    np.testing.assert_array_equal(full.values[full.oat_rows(1)[1]], [1.0, distributions.percentiles(
        cfg.uncertainty.parameters[1])[1]])  # parameter 1 at its 95th percentile, the other nominal


def test_the_first_half_of_a_saltelli_sample_is_the_study_at_half_the_base_points():
    """What the N versus 2N check relies on: SALib's scrambled Sobol' sequence of 2N base
    points begins with that of N (same seed), so the first N blocks are the N study."""
    d = 4
    np.testing.assert_array_equal(unit_sample("sobol", d, 64, seed=3)[: 32 * (d + 2)],
                                  unit_sample("sobol", d, 32, seed=3))


def test_the_halving_check_on_the_ishigami_function():
    """N = 1024 against 2N = 2048 on the Ishigami function (analytic indices above): the
    half's indices are those of the 1024-point study (a second path: its own sample), and
    every 2048-point index lies inside the 1024-point interval; moved by twice that
    interval, an index is reported outside."""
    names = ["x1", "x2", "x3"]
    y = _ishigami(unit_sample("sobol", 3, 2048, seed=1))
    full = analysis.sobol_indices(y, names, 0.95, seed=1)
    half = analysis.sobol_halving(y, names, 0.95, 1, full)
    alone = analysis.sobol_indices(_ishigami(unit_sample("sobol", 3, 1024, seed=1)), names, 0.95, seed=1)
    assert half["base_samples"] == 1024
    for n in names:
        assert half["indices"][n]["S1"] == pytest.approx(alone[n]["S1"], abs=1e-12)
        assert half["indices"][n]["ST"] == pytest.approx(alone[n]["ST"], abs=1e-12)
    assert half["stable"] and half["outside"] == []
    moved = {n: dict(v) for n, v in full.items()}
    moved["x2"]["ST"] += 2.0 * half["indices"]["x2"]["ST_conf"]
    again = analysis.sobol_halving(y, names, 0.95, 1, moved)
    assert not again["stable"] and again["outside"] == ["x2 ST"]


def test_the_sobol_study_s_probability_counts_the_a_and_b_rows_by_hand():
    """Saltelli plans: the probability is the count of successful A and B rows (block k:
    rows first + k (D + 2) and first + k (D + 2) + D + 1), failed analyses in the
    denominator as failures -- counted here from the margins, not by summarise's path."""
    params = [_uniform("uncertainty.cd0_subsonic", 0.9, 1.1), _uniform("uncertainty.base_drag", 0.8, 1.2)]
    cfg = _config(method="sobol", samples=64, params=params)
    plan = make_uq_plan(cfg)
    rows = _synthetic_rows(plan, np.random.default_rng(5))
    s = summarise(cfg, plan, rows)["success"]
    block, first = len(params) + 2, plan.first_sample
    ab = [first + k * block + j for k in range(64) for j in (0, block - 1)]
    count = sum(1 for i in ab if rows[i]["status"] == "ok"
                and rows[i]["return.downrange_at_landing_km"] <= 0.0
                and rows[i]["upper_stage.propellant_remaining_kg"] >= 0.0
                and rows[i]["upper_stage.orbit.reached"] == 1.0
                and rows[i]["upper_stage.coast_floor_margin_km"] >= -1e-6)
    assert any(rows[i]["status"] == "failed" for i in ab)
    assert s["samples"] == 128 and s["count"] == count and 0 < count < 128
