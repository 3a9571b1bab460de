"""Propulsion model (thesis section 2.1, Eq. 2.1-2.8) and its validation (section 2.5.1)."""
from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_partials

from tsto_mdo.case import load_case
from tsto_mdo.components.propulsion import PropulsionComp
from tsto_mdo.constants import G0, P_SEA_LEVEL
from tsto_mdo.physics import propulsion as prop
from tsto_mdo.physics.propellants import propellant_density

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).with_name("data") / "engines.csv"

# Thesis Table 2.3: mean absolute error after zeta_F = 0.93 is 1.9-2.9 %; limit here 4 %.
MAE_LIMIT_PCT = 4.0


def _engines():
    with DATA.open() as fh:
        rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))]
    return rows


def _num(s):
    return float(s) if s.strip() else None


def _params(row):
    return prop.EngineParams(
        fuel="RP-1", oxidizer=row["oxidizer"], oxidizer_concentration=_num(row["h2o2_concentration"]) or 1.0,
        mixture_ratio=float(row["mixture_ratio"]), chamber_pressure=float(row["pc_MPa"]) * 1e6,
        mass_flow=float(row["mass_flow_kg_s"]) / int(row["count"]), count=int(row["count"]),
        expansion_ratio=_num(row["expansion_ratio"]), exit_diameter=_num(row["exit_diameter_m"]),
        quality_factor=0.93)


# --------------------------------------------------------------------------- CEA
def test_cea_spot_rp1_h2o2_90():
    """RP-1 / 90 % H2O2, O/F 7, 120 bar: Tc 2791 K, M 21.74, gamma 1.150, c* 1615 m/s (NASA CEA)."""
    c = prop.combustion_properties("RP-1", "H2O2", 0.90, 7.0, 120e5)
    assert c.chamber_temperature == pytest.approx(2791.0, abs=2.0)
    assert c.molar_mass == pytest.approx(21.74, abs=0.01)
    assert c.gamma == pytest.approx(1.150, abs=0.001)
    assert c.c_star_cea == pytest.approx(1615.0, abs=2.0)
    # Eq. 2.3 with CEA's chamber gamma reproduces CEA's own c* to 1 %
    c_star = prop.characteristic_velocity(c.chamber_temperature, c.molar_mass, c.gamma)
    assert c_star == pytest.approx(c.c_star_cea, rel=0.01)


def test_cea_cache_hit_no_second_call(monkeypatch):
    prop.combustion_cache_clear()
    t0 = time.perf_counter()
    first = prop.combustion_properties("RP-1", "LOX", 1.0, 2.5, 7.0e6)
    t_cold = time.perf_counter() - t0

    def no_cea(*args, **kwargs):
        raise AssertionError("CEA called on a cache hit")
    monkeypatch.setattr(prop, "_solve_cea", no_cea)
    t0 = time.perf_counter()
    second = prop.combustion_properties("RP-1", "LOX", 0.5, 2.5, 7.0e6)  # concentration ignored for LOX
    t_warm = time.perf_counter() - t0
    assert second is first
    assert prop.combustion_cache_info().hits >= 1
    print(f"\nCEA solve {t_cold * 1e3:.2f} ms, cached {t_warm * 1e6:.1f} us")
    assert t_warm < t_cold


def test_cea_isp_cross_check():
    """Ideal vacuum Isp of Eq. 2.2-2.7 (frozen chamber gamma) vs CEA's shifting-equilibrium Isp.

    With the chamber gamma held constant the model is within 3 % of CEA over the
    expansion ratios of interest (measured +0.4 to +2.8 %: the low chamber gamma kept
    through the nozzle overestimates the expansion work of the cooling gas).
    """
    for ox, conc, mr, pc, eps in (("H2O2", 0.90, 7.0, 12e6, 20.0), ("H2O2", 0.98, 7.0, 10e6, 100.0),
                                  ("LOX", 1.0, 2.6, 18e6, 35.0)):
        c = prop.combustion_properties("RP-1", ox, conc, mr, pc)
        c_star = prop.characteristic_velocity(c.chamber_temperature, c.molar_mass, c.gamma)
        x = prop.exit_pressure_ratio(eps, c.gamma)
        isp_model = prop.specific_impulse(prop.thrust_coefficient(c.gamma, x, eps, 0.0, pc), c_star)
        isp_cea = prop.cea_vacuum_isp("RP-1", ox, conc, mr, pc, eps)
        assert isp_model == pytest.approx(isp_cea, rel=0.03), (ox, eps, isp_model, isp_cea)


# --------------------------------------------------------------------------- Eq. 2.1-2.8
def test_vandenkerckhove_spot():
    # gamma = 1.4: Gamma = 0.6847 (textbook value)
    assert prop.vandenkerckhove(1.4) == pytest.approx(0.684731, rel=1e-5)


@pytest.mark.parametrize("gamma", [1.13, 1.2, 1.4])
def test_exit_pressure_round_trip(gamma):
    """Eq. 2.6 solved for pe/pc returns the supersonic root: f(x(eps)) = eps and x < x*."""
    eps = np.array([1.5, 4.0, 16.0, 80.0, 300.0])
    x = prop.exit_pressure_ratio(eps, gamma)
    np.testing.assert_allclose(prop.area_ratio(x, gamma), eps, rtol=1e-10)
    x_star = (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))
    assert np.all(x < x_star) and np.all(np.diff(x) < 0.0)


def test_exit_pressure_complex_step_derivative():
    """d(pe/pc)/d(eps) by complex step equals the implicit derivative 1 / (df/dx)."""
    g, eps, h = 1.15, 25.0, 1e-30
    d_cs = prop.exit_pressure_ratio(eps + 1j * h, g).imag / h
    x = prop.exit_pressure_ratio(eps, g)
    dx = 1e-7 * x
    d_fd = 2 * dx / (prop.area_ratio(x + dx, g) - prop.area_ratio(x - dx, g))
    assert d_cs == pytest.approx(d_fd, rel=1e-6)


def test_thrust_coefficient_ambient_and_linearity():
    c = prop.combustion_properties("RP-1", "H2O2", 0.90, 7.0, 10e6)
    r = prop.nozzle_performance(c.chamber_temperature, c.molar_mass, c.gamma, 10e6, 50.0, 0.5)
    assert r["cf_vac"] > r["cf_sl"]
    # Vacuum C_F of an optimally expanded nozzle (pe = pa) is momentum only; classic result:
    # dC_F/d(eps) = (pe - pa)/pc, so C_F,vac grows with eps
    eps = np.array([10.0, 20.0, 40.0])
    cf = prop.thrust_coefficient(c.gamma, prop.exit_pressure_ratio(eps, c.gamma), eps, 0.0, 10e6)
    assert np.all(np.diff(cf) > 0)
    # Thrust linear in p_a with slope -zeta A_e (Eq. 2.7 x mdot c*, Eq. 2.8)
    perf = prop.engine_performance(prop.EngineParams(fuel="RP-1", oxidizer="H2O2", oxidizer_concentration=0.9,
                                                     mixture_ratio=7.0, chamber_pressure=10e6, mass_flow=50.0,
                                                     exit_diameter=0.5, count=3))
    pa = np.array([0.0, 2e4, 5e4, P_SEA_LEVEL])
    f = perf.thrust_total(pa)
    np.testing.assert_allclose(np.diff(f) / np.diff(pa), -0.93 * perf.exit_area_total, rtol=1e-12)
    assert f[0] == pytest.approx(perf.thrust_vac_total, rel=1e-12)
    assert f[-1] == pytest.approx(perf.thrust_sl_total, rel=1e-10)
    st = perf.stage_thrust()
    np.testing.assert_allclose(st.thrust(pa), f, rtol=1e-12)
    assert st.isp_vac == pytest.approx(perf.isp_vac, rel=1e-12)
    # Eq. 2.1: F = mdot Isp g0, per engine, and Eq. 2.8 ratio
    assert perf.thrust_vac == pytest.approx(perf.mass_flow * perf.isp_vac * G0, rel=1e-12)
    assert prop.quality_factor(perf.isp_vac, perf.isp_vac / 0.93) == pytest.approx(0.93)


@pytest.mark.parametrize("change, match", [
    ({"mass_flow": -1.0}, "mass_flow"),
    ({"exit_diameter": 0.05}, "expansion ratio"),  # exit narrower than the throat
    ({"chamber_pressure": 0.0}, "chamber_pressure"),
    ({"mixture_ratio": -2.0}, "mixture_ratio"),
    ({"oxidizer": "N2O4"}, "oxidizer"),
    ({"oxidizer_concentration": 0.2}, "oxidizer_concentration"),
    ({"quality_factor": 1.2}, "quality factor"),
])
def test_bad_inputs_clear_error(change, match):
    base = dict(fuel="RP-1", oxidizer="H2O2", oxidizer_concentration=0.9, mixture_ratio=7.0,
                chamber_pressure=10e6, mass_flow=50.0, exit_diameter=0.5)
    base.update(change)
    with pytest.raises(prop.PropulsionInputError, match=match):
        prop.engine_performance(prop.EngineParams(**base))


def test_propellant_densities():
    assert propellant_density("LOX") == pytest.approx(1141.2, rel=1e-3)
    assert 799.0 <= propellant_density("RP-1") <= 815.0
    assert propellant_density("H2O2", 0.90) == pytest.approx(1392.0, rel=2e-3)
    assert propellant_density("H2O2", 1.0) == pytest.approx(1450.0, rel=2e-3)
    # monotonic between water and pure peroxide
    assert propellant_density("H2O2", 0.85) < propellant_density("H2O2", 0.90) < propellant_density("H2O2", 0.98)
    with pytest.raises(ValueError, match="propellant"):
        propellant_density("MMH")
    with pytest.raises(ValueError, match="concentration"):
        propellant_density("H2O2", 1.5)


# --------------------------------------------------------------------------- validation
def test_validation_table_2_2():
    """Seven engines of Table 2.2: MAE after zeta_F = 0.93 <= 4 % for F_vac, F_sl, Isp_vac, Isp_sl."""
    keys = (("F_vac", "ref_F_vac_kN"), ("F_sl", "ref_F_sl_kN"), ("Isp_vac", "ref_Isp_vac_s"), ("Isp_sl", "ref_Isp_sl_s"))
    errors = {k: [] for k, _ in keys}
    lines = [f"{'engine':10s} " + " ".join(f"{k:>8s} {'ref':>8s} {'err%':>6s}" for k, _ in keys)]
    for row in _engines():
        p = prop.engine_performance(_params(row))
        model = {"F_vac": p.thrust_vac_total / 1e3, "F_sl": p.thrust_sl_total / 1e3,
                 "Isp_vac": p.isp_vac, "Isp_sl": p.isp_sl}
        cells = []
        for k, col in keys:
            ref = _num(row[col])
            if ref is None:
                cells.append(f"{model[k]:8.1f} {'-':>8s} {'-':>6s}")
                continue
            err = 100.0 * (model[k] / ref - 1.0)
            errors[k].append(err)
            cells.append(f"{model[k]:8.1f} {ref:8.1f} {err:+6.1f}")
        lines.append(f"{row['engine']:10s} " + " ".join(cells))
    mae = {k: float(np.mean(np.abs(v))) for k, v in errors.items()}
    mre = {k: float(np.mean(v)) for k, v in errors.items()}
    lines.append("MAE %     " + " ".join(f"{mae[k]:24.2f}" for k, _ in keys))
    lines.append("mean err %" + " ".join(f"{mre[k]:24.2f}" for k, _ in keys))
    table = "\n".join(lines)
    print("\n" + table)
    assert len(errors["F_vac"]) == 7 and len(errors["F_sl"]) == 6
    assert all(m <= MAE_LIMIT_PCT for m in mae.values()), table


# --------------------------------------------------------------------------- baseline
# Table 4.1 (vacuum figures, see cases/baseline.toml): reached to 0.05 %; asserted at 0.5 %.
BASELINE_TOL = 0.005


def test_baseline_reproduces_table_4_1():
    case = load_case(ROOT / "cases" / "baseline.toml")
    first = prop.engine_performance(case.first_stage.engine)
    upper = prop.engine_performance(case.upper_stage.engine)
    assert first.thrust_vac_total == pytest.approx(531e3, rel=BASELINE_TOL)
    assert first.isp_vac == pytest.approx(302.0, rel=BASELINE_TOL)
    assert upper.thrust_vac_total == pytest.approx(39.8e3, rel=BASELINE_TOL)
    assert upper.isp_vac == pytest.approx(338.0, rel=BASELINE_TOL)
    # the first stage must still produce thrust at take-off
    assert first.thrust_sl_total > 0.8 * first.thrust_vac_total


# --------------------------------------------------------------------------- component
def _problem(engine):
    """The component of ``engine``: its choices as options, its numbers set on the inputs."""
    from tsto_mdo import names
    p = om.Problem()
    p.model.add_subsystem("prop", PropulsionComp(stage="first_stage", **PropulsionComp.case_options(engine)),
                          promotes=["*"])
    p.setup(force_alloc_complex=True)
    for key in ("mixture_ratio", "chamber_pressure_MPa", "mass_flow_kg_s", "exit_diameter_m", "thrust_quality_factor"):
        path = "first_stage.engine." + key
        p.set_val(names.variable(path), getattr(engine, key), units=names.units(path))
    return p


def test_component_matches_physics_and_partials():
    # A fixed engine of its own, not the calibrated case: at the baseline's 7.8 MPa the exit
    # pressure happens to be stationary in O/F (d pe / d(O/F) ~ 0.5 Pa on 43 kPa), where a
    # relative comparison of two difference quotients measures only their noise.
    from tsto_mdo.case import Engine
    engine = Engine(fuel="RP-1", oxidizer="H2O2", oxidizer_concentration=0.98, mixture_ratio=7.0,
                    chamber_pressure_MPa=12.0, mass_flow_kg_s=179.3, exit_diameter_m=0.903)
    p = _problem(engine)
    p.run_model()
    ref = prop.engine_performance(engine)
    assert p.get_val("first_stage:thrust_vac", units="N")[0] == pytest.approx(ref.thrust_vac_total, rel=1e-12)
    assert p.get_val("first_stage:thrust_sl", units="N")[0] == pytest.approx(ref.thrust_sl_total, rel=1e-12)
    assert p.get_val("first_stage:isp_sl", units="s")[0] == pytest.approx(ref.isp_sl, rel=1e-12)
    assert p.get_val("first_stage:exit_pressure", units="Pa")[0] == pytest.approx(ref.exit_pressure, rel=1e-12)
    assert p.get_val("first_stage:mass_flow", units="kg/s")[0] == pytest.approx(engine.count * engine.mass_flow_kg_s)
    assert p.get_val("first_stage:quality_factor")[0] == pytest.approx(0.93)
    data = p.check_partials(method="fd", form="central", step=1e-6, step_calc="rel",
                            out_stream=None, compact_print=True)
    # Partials w.r.t. mass flow and exit diameter are complex-step exact.
    smooth = {k: v for k, v in data["prop"].items() if k[1] in ("first_stage:engine:mass_flow", "first_stage:engine:exit_diameter")}
    assert_check_partials({"prop": smooth}, atol=1e-6, rtol=1e-6)
    # O/F and pc go through CEA (central differences, relative step 1e-4, on converged
    # equilibria). Checked with a 10x larger step so the two differences are independent;
    # CEA's convergence noise limits steps below ~1e-5.
    data = p.check_partials(method="fd", form="central", step=1e-3, step_calc="rel",
                            out_stream=None, compact_print=True)
    cea = {k: v for k, v in data["prop"].items() if k[1] in ("first_stage:engine:mixture_ratio", "first_stage:engine:chamber_pressure")}
    assert_check_partials({"prop": cea}, atol=1e-6, rtol=2e-3)


def test_component_bad_design_raises_analysis_error():
    case = load_case(ROOT / "cases" / "baseline.toml")
    p = _problem(case.first_stage.engine)
    p.set_val("first_stage:engine:exit_diameter", 0.1, units="m")  # smaller than the throat
    with pytest.raises(om.AnalysisError, match="expansion ratio"):
        p.run_model()
