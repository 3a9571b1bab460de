"""Vehicle group: mass loop closed by an OpenMDAO solver, thesis Table 4.1 / 5.2 reproduction."""
import math
from pathlib import Path

import pytest

from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.groups.vehicle import build_vehicle_problem, mass_loop_convergence, vehicle_summary
from tsto_mdo.physics.mass import FIRST_STAGE_ROWS, UPPER_STAGE_ROWS
from tsto_mdo.reporting.tolerances import rel_tol

CASES = Path(__file__).resolve().parents[1] / "cases"

# Thesis Table 4.1 (baseline) and Table 5.2 (parallel fuselage), kg
BASELINE = {"fs_total": 43556.0, "fs_dry": 6998.0, "us_dry": 308.0, "us_total": 6558.0}
PARALLEL_22T = {"fs_dry": 5234.0, "fs_dry_change": 5234.0 / 6998.0 - 1.0}  # -25 %


def _run(config):
    prob = build_vehicle_problem(config)
    prob.run_model()
    return prob, vehicle_summary(prob, config)


@pytest.fixture(scope="module")
def baseline():
    config = load_case(CASES / "baseline.toml")
    return (config, *_run(config))


@pytest.fixture(scope="module")
def parallel():
    config = load_case(CASES / "parallel_fuselage.toml")
    return (config, *_run(config))


def test_baseline_masses_table_4_1(baseline):
    _, _, s = baseline
    fs, us = s["first_stage"], s["upper_stage"]
    print(f"\nfirst stage dry {fs['dry_mass_kg']:.0f} kg (thesis 6998), total {fs['total_mass_kg']:.0f} kg "
          f"(43556); upper stage dry {us['dry_mass_kg']:.0f} kg (308)")
    tol = {k: rel_tol(k, "Table 4.1") for k in ("first_stage.dry_mass_kg", "first_stage.total_mass_kg",
                                                "upper_stage.dry_mass_kg")}
    assert fs["dry_mass_kg"] == pytest.approx(BASELINE["fs_dry"], rel=tol["first_stage.dry_mass_kg"])
    assert fs["total_mass_kg"] == pytest.approx(BASELINE["fs_total"], rel=tol["first_stage.total_mass_kg"])
    assert us["dry_mass_kg"] == pytest.approx(BASELINE["us_dry"], rel=tol["upper_stage.dry_mass_kg"])
    assert fs["propellant_mass_fraction"] == pytest.approx(30000.0 / fs["total_mass_kg"])
    assert us["propellant_mass_fraction"] == pytest.approx(6000.0 / (6000.0 + us["dry_mass_kg"] + 250.0))


def test_mass_loop_converged_and_consistent(baseline):
    config, prob, s = baseline
    loop = s["mass_loop"]
    assert loop["solver"] == "NonlinearBlockGS"
    assert 2 <= loop["iterations"] < config.solver.mass_loop.max_iterations
    assert loop["residual_norm_rel"] < 1e-10
    fs, us = s["first_stage"], s["upper_stage"]
    parts = fs["dry_mass_kg"] + fs["propellant_mass_kg"] + us["total_mass_kg"]
    assert abs(fs["total_mass_kg"] - parts) / fs["total_mass_kg"] < 1e-9
    assert abs(us["total_mass_kg"] - (us["dry_mass_kg"] + 6000.0 + 250.0)) / us["total_mass_kg"] < 1e-12


def test_newton_solver_gives_the_same_vehicle(baseline):
    config, _, s = baseline
    newton = with_overrides(config, {"solver.mass_loop.type": "newton"})
    prob, s2 = _run(newton)
    loop = mass_loop_convergence(prob)
    assert loop["solver"] == "NewtonSolver" and loop["iterations"] <= 6 and loop["residual_norm_rel"] < 1e-10
    assert s2["first_stage"]["dry_mass_kg"] == pytest.approx(s["first_stage"]["dry_mass_kg"], rel=1e-9)


def test_breakdown_rows_are_table_2_1_and_sum_to_dry_mass(baseline):
    _, _, s = baseline
    for st, rows in (("first_stage", FIRST_STAGE_ROWS), ("upper_stage", UPPER_STAGE_ROWS)):
        b = s[st]["mass_breakdown_kg"]
        assert tuple(b) == rows and len(rows) == (15 if st == "first_stage" else 11)
        assert sum(b.values()) == pytest.approx(s[st]["dry_mass_kg"], rel=1e-12)
        assert all(v >= 0.0 and math.isfinite(v) for v in b.values())
    # storable propellants (RP-1 / H2O2): no tank insulation (Eq. 2.20)
    assert s["first_stage"]["mass_breakdown_kg"]["tank_thermal_protection"] == 0.0


def test_summary_has_the_contract_2_vehicle_keys(baseline):
    _, _, s = baseline
    assert s["case"] == "baseline"
    for key in ("total_mass_kg", "dry_mass_kg", "propellant_mass_kg", "propellant_mass_fraction", "thrust_vac_kN",
                "thrust_sl_kN", "isp_vac_s", "isp_sl_s", "fuselage_length_m", "wing_area_m2"):
        assert math.isfinite(s["first_stage"][key]), key
    for key in ("total_mass_kg", "dry_mass_kg", "propellant_mass_kg", "payload_mass_kg",
                "propellant_mass_fraction", "thrust_vac_kN", "isp_vac_s"):
        assert math.isfinite(s["upper_stage"][key]), key
    assert s["upper_stage"]["payload_mass_kg"] == 250.0
    # Table 4.1: S = 40.7 m2 (printed to 0.1 m2) for the panel of span 11.35 m, chords 5.72 / 1.45 m,
    # whose trapezoid is 40.69 m2 (tsto_mdo/data/thesis_tables.toml [baseline] wing)
    assert s["first_stage"]["wing_area_m2"] == pytest.approx(40.69, abs=0.01)


def test_dry_mass_uncertainty_factors_section_4_4_1(baseline):
    config, _, s = baseline
    _, up = _run(with_overrides(config, {"uncertainty.first_stage_dry_mass": 1.04}))
    # the heavier stage also raises W_TO, and the airframe relations grow with it
    assert up["first_stage"]["dry_mass_kg"] > 1.04 * s["first_stage"]["dry_mass_kg"]
    assert up["upper_stage"]["dry_mass_kg"] == pytest.approx(s["upper_stage"]["dry_mass_kg"], rel=1e-12)
    _, up2 = _run(with_overrides(config, {"uncertainty.upper_stage_dry_mass": 0.96}))
    assert up2["upper_stage"]["dry_mass_kg"] == pytest.approx(0.96 * s["upper_stage"]["dry_mass_kg"], rel=1e-12)
    assert up2["first_stage"]["total_mass_kg"] < s["first_stage"]["total_mass_kg"]


def test_parallel_layout_section_5_2(baseline, parallel):
    base_cfg, _, base = baseline
    _, _, par = parallel
    assert par["first_stage"]["propellant_mass_kg"] == 22000.0
    _, series22 = _run(with_overrides(base_cfg, {"first_stage.propellant_mass_kg": 22000.0,
                                                 "upper_stage.propellant_mass_kg": 5000.0}))
    dry_par, dry_ser = par["first_stage"]["dry_mass_kg"], series22["first_stage"]["dry_mass_kg"]
    change = dry_par / base["first_stage"]["dry_mass_kg"] - 1.0
    print(f"\nparallel 22 t: dry {dry_par:.0f} kg (thesis 5234), series 22 t: {dry_ser:.0f} kg, "
          f"change vs baseline {100 * change:.1f} % (thesis {100 * PARALLEL_22T['fs_dry_change']:.1f} %)")
    assert dry_par < dry_ser  # lower at equal propellant (shorter, stubbier fuselage)
    assert dry_par == pytest.approx(PARALLEL_22T["fs_dry"], rel=rel_tol("first_stage.dry_mass_kg", "Table 5.2"))
    assert change == pytest.approx(PARALLEL_22T["fs_dry_change"], rel=rel_tol("first_stage_dry_mass_change_pct"))
    assert par["first_stage"]["fuselage_length_m"] < series22["first_stage"]["fuselage_length_m"]


def test_total_derivatives_through_the_mass_loop():
    from openmdao.utils.assert_utils import assert_check_totals
    config = with_overrides(load_case(CASES / "baseline.toml"), {"solver.mass_loop.type": "newton"})
    prob = build_vehicle_problem(config)
    prob.model.add_design_var("first_stage:propellant_mass")
    prob.model.add_design_var("first_stage:structure:dive_dynamic_pressure")
    prob.model.add_design_var("first_stage:wing:panels:span")
    prob.model.add_objective("vehicle:takeoff_mass")
    prob.model.add_constraint("upper_stage:propellant_mass_fraction", upper=1.0)
    prob.setup(check=False, force_alloc_complex=True)
    prob.run_model()
    data = prob.check_totals(method="fd", form="central", step=1e-5, step_calc="rel", out_stream=None)
    assert_check_totals(data, atol=1e-3, rtol=1e-4)
