"""Geometry model (thesis section 2.2, Eq. 2.9-2.16): formulas, layouts, body shape, baseline."""
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_partials
from case_component import case_problem
from partials_check import check_partials_declared

from tsto_mdo.case import load_case
from tsto_mdo.components.geometry import GeometryComp
from tsto_mdo.components.planform import PlanformComp
from tsto_mdo.groups.vehicle import build_vehicle_problem, vehicle_body_shape
from tsto_mdo.physics import geometry as geo
from tsto_mdo.reporting.tolerances import rel_tol

CASES = Path(__file__).resolve().parents[1] / "cases"

# Thesis Table 2.4, "estimated" column (Eq. 2.14), with the vacuum thrust the estimate
# is evaluated at. The thesis prints no thrust in Table 2.4; these are published vacuum
# thrusts (Table 2.2 "actual" column, else the public sources tagged): Merlin 1D, RD-191,
# YF-100 from thesis Table 2.2; RD-180 4152 kN, RD-0124A 294.3 kN, RD-58M 83.36 kN
# [RealismOverhaul configs]; Rutherford Vacuum 25.8 kN [Wikipedia]; RD-120 835 kN
# [Flightglobal] (Table 2.2's 912 kN would give 1034 kg, not the 947 kg of Table 2.4:
# the thesis used the ~833 kN figure here).
# Left out: RD-171 (the thesis estimate implies 7.55 MN, neither the published 7.90 MN
# vacuum nor the sea-level thrust) and Dawn Mk-II (thrust not published).
TABLE_2_4 = [  # engine, F_vac [kN], thesis length [m], thesis mass [kg]
    ("RD-120", 835.0, 3.04, 947),
    ("RD-58M", 83.36, 1.80, 120),
    ("Merlin 1D", 742.4, 2.97, 847),
    ("RD-180", 4152.0, 4.39, 4609),
    ("RD-191", 2090.0, 3.75, 2330),
    ("RD-0124A", 294.3, 2.40, 353),
    ("Rutherford", 25.8, 1.38, 56),
    ("YF-100", 1339.0, 3.39, 1507),
]


@pytest.mark.parametrize("name, thrust_kN, length, _mass", TABLE_2_4)
def test_engine_length_table_2_4(name, thrust_kN, length, _mass):
    assert geo.engine_length(thrust_kN * 1e3) == pytest.approx(length, rel=0.01), name


def test_tank_volume_is_mass_over_density():
    # Eq. 2.10-2.11 print M * rho; the physical relation is M / rho
    assert geo.tank_volume(1620.0, 810.0) == pytest.approx(2.0)


def test_tank_sphere_when_it_fits_and_cylinder_otherwise():
    d = 2.4
    v_sphere = np.pi * d**3 / 6
    length, tank_d, sphere = geo.tank_dimensions(0.5 * v_sphere, d)
    assert sphere and tank_d == pytest.approx(d * 0.5 ** (1 / 3)) and length == pytest.approx(tank_d)
    length, tank_d, sphere = geo.tank_dimensions(3.0 * v_sphere, d)
    # Eq. 2.12: V = pi D^3/6 + pi D^2/4 (l - D)  ->  recomputed volume equals the input
    assert not sphere and tank_d == d
    assert np.pi * d**3 / 6 + np.pi * d**2 / 4 * (length - d) == pytest.approx(3.0 * v_sphere)
    # continuous at the switch
    l_lo, _, _ = geo.tank_dimensions(v_sphere * (1 - 1e-9), d)
    l_hi, _, _ = geo.tank_dimensions(v_sphere * (1 + 1e-9), d)
    assert l_lo == pytest.approx(d, rel=1e-8) and l_hi == pytest.approx(d, rel=1e-8)


def test_stage_lengths_are_the_sums_of_eq_2_9_and_2_15():
    assert geo.upper_stage_length(1.5, 2.0, 1.2, 0.97) == pytest.approx(5.67)
    assert geo.first_stage_length(2.7, 5.0, 2.1, 5.6, 3.36, "series") == pytest.approx(18.76)
    # parallel: the upper stage lies over the tanks, the longer of the two counts
    assert geo.first_stage_length(2.7, 5.0, 2.1, 5.6, 3.36, "parallel") == pytest.approx(2.7 + 7.1 + 3.36)
    assert geo.first_stage_length(2.7, 2.0, 1.1, 5.6, 3.36, "parallel") == pytest.approx(2.7 + 5.6 + 3.36)
    with pytest.raises(ValueError, match="layout"):
        geo.first_stage_length(1, 1, 1, 1, 1, "tandem")


def test_twin_circle_hull_limits():
    # equal circles: a stadium, pi r^2 + (2r)(2r)
    area, perim, height = geo.twin_circle_hull(2.0, 2.0)
    assert area == pytest.approx(np.pi + 4.0) and perim == pytest.approx(2 * np.pi + 4.0) and height == 4.0
    # vanishing upper circle: the lower circle alone
    area, perim, _ = geo.twin_circle_hull(2.0, 1e-9)
    assert area == pytest.approx(np.pi, rel=1e-6) and perim == pytest.approx(2 * np.pi, rel=1e-6)


def test_body_volume_and_wetted_area_match_ogive_cylinder():
    length, l_nose, radius = 15.0, 3.36, 1.2
    x, area, perim = geo.body_distribution(length, l_nose, np.pi * radius**2, 2 * np.pi * radius, n=801)
    volume, wetted = geo.body_integrals(x, area, perim)
    rho = (radius**2 + l_nose**2) / (2 * radius)
    # tangent ogive volume, closed form
    v_ogive = np.pi * ((l_nose * rho**2 - l_nose**3 / 3) - (rho - radius) * rho**2 * np.arcsin(l_nose / rho))
    assert volume == pytest.approx(v_ogive + np.pi * radius**2 * (length - l_nose), rel=1e-4)
    # ogive surface: 2 pi int r sqrt(1+r'^2) dx, by fine quadrature
    xs = np.linspace(0, l_nose, 200001)
    r = geo.tangent_ogive_radius(xs, l_nose, radius)
    s_ogive = np.trapezoid(2 * np.pi * r * np.sqrt(1 + np.gradient(r, xs) ** 2), xs)
    assert wetted == pytest.approx(s_ogive + 2 * np.pi * radius * (length - l_nose), rel=1e-3)
    assert area[0] == pytest.approx(0.0, abs=1e-12) and area[-1] == pytest.approx(np.pi * radius**2)


def test_tail_arm_spot_value():
    # wing: c_r 5.72, MAC 4.009 at x_le 2.274; tail c_r 2.5, c_t 1.0, b 2.2, 45 deg; both TEs at the base
    arm = geo.wing_tail_arm(18.0, 5.72, 2.2735, 4.0090, 2.5, 1.0, 2.2, np.radians(45.0))
    y_mac = 2.2 / 3 * (1 + 0.8) / 1.4
    mac_vt = 2 / 3 * 2.5 * (1 + 0.4 + 0.16) / 1.4
    expected = (18.0 - 2.5 + y_mac + mac_vt / 4) - (18.0 - 5.72 + 2.2735 + 4.009 / 4)
    assert arm == pytest.approx(expected)


@pytest.fixture(scope="module")
def baseline():
    config = load_case(CASES / "baseline.toml")
    prob = build_vehicle_problem(config)
    prob.run_model()
    return config, prob


def test_baseline_planform_table_4_1(baseline):
    _, prob = baseline
    assert prob.get_val("first_stage:wing:area", units="m**2")[0] == pytest.approx(40.7, abs=0.05)
    assert prob.get_val("first_stage:wing:aspect_ratio")[0] == pytest.approx(3.16, abs=0.01)
    assert prob.get_val("first_stage:wing:span", units="m")[0] == pytest.approx(11.35)
    assert prob.get_val("first_stage:wing:taper_ratio")[0] == pytest.approx(1.45 / 5.72)


@pytest.mark.xfail(strict=True, reason=(
    "Eq. 2.9-2.16 as printed give 18.62 m (engine 2.75 + oxidizer 4.83 + fuel 2.07 + upper stage "
    "5.61 + nose 3.36 m), +19 % over Table 4.1's 15.6 m. Readings that would land within 10 %: "
    "Eq. 2.14 in kN 15.24 m (Table 2.4 shows N), nose left out 15.26 m, first-stage engine outside "
    "the body 15.87 m, tanks without end caps 14.67 m (Eq. 2.12 prints caps); H2O2 grade 85-100 % "
    "and O/F 6-8 move it by -0.1/+0.3 m only. None is supported by the text (Eq. 2.15 contains "
    "l_eng1 and l_nose); the dry mass is q_L-calibrated under each, and the parallel case of "
    "Table 5.2 (-25.2 %) is matched best by the printed equations (-27.2 % against -27.2 / -29.1 / "
    "-28.0 %). Reported miss."))
def test_baseline_fuselage_length_within_10pct_of_15_6_m(baseline):
    _, prob = baseline
    assert prob.get_val("first_stage:fuselage:length", units="m")[0] == pytest.approx(15.6, rel=rel_tol("fuselage.length_m"))


def test_baseline_fuselage_length_is_eq_2_15(baseline):
    _, prob = baseline
    g = lambda n: prob.get_val(n, units="m")[0]  # noqa: E731
    parts = (g("first_stage:engine:length") + g("first_stage:oxidizer_tank_length")
             + g("first_stage:fuel_tank_length") + g("upper_stage:length") + 1.4 * 2.4)
    assert g("first_stage:fuselage:length") == pytest.approx(parts, rel=1e-12)
    assert g("upper_stage:length") == pytest.approx(
        g("upper_stage:engine:length") + g("upper_stage:oxidizer_tank_length") + g("upper_stage:fuel_tank_length")
        + 0.97, rel=1e-12)


def test_body_shape_for_aero(baseline):
    _, prob = baseline
    shape = vehicle_body_shape(prob)
    assert shape.length == pytest.approx(prob.get_val("first_stage:fuselage:length")[0])
    assert shape.base_area == pytest.approx(np.pi * 1.2**2)
    assert shape.x[0] == 0.0 and shape.x[-1] == pytest.approx(shape.length)
    assert np.all(np.diff(shape.x) > 0) and np.all(np.diff(shape.area) >= -1e-12)
    # a cylinder of the same length bounds volume and wetted area from above
    assert shape.volume < np.pi * 1.2**2 * shape.length
    assert shape.wetted_area < 2 * np.pi * 1.2 * shape.length


def test_parallel_layout_is_shorter_with_larger_base():
    series = load_case(CASES / "baseline.toml")
    par = load_case(CASES / "parallel_fuselage.toml")
    out = {}
    for key, c in (("series", series), ("parallel", par)):
        prob = build_vehicle_problem(c)
        prob.set_val("first_stage:propellant_mass", 22000.0)
        prob.set_val("upper_stage:propellant_mass", 5000.0)
        prob.run_model()
        out[key] = {n: prob.get_val(f"first_stage:fuselage:{n}")[0] for n in ("length", "base_area", "height", "wetted_area")}
    assert out["parallel"]["length"] < out["series"]["length"] - 3.0
    assert out["parallel"]["base_area"] > out["series"]["base_area"]  # section 5.2: larger base
    assert out["parallel"]["height"] == pytest.approx(2.4 + 1.6)
    # section 2.2: the alternative packaging has a "lower wetted surface area" (a layout with the
    # upper stage over the fuel tank alone would be 16.5 m long with ~158 m2, more than the series)
    assert out["parallel"]["wetted_area"] < out["series"]["wetted_area"]


def test_partials_geometry_and_planform():
    for layout in ("series", "parallel"):
        config = load_case(CASES / ("baseline.toml" if layout == "series" else "parallel_fuselage.toml"))
        comp = GeometryComp(**GeometryComp.case_options(config), n_stations=9)
        prob = case_problem(config, comp, "g")
        prob.setup(force_alloc_complex=True)
        prob.set_val("first_stage:thrust_vac", 531e3)
        prob.set_val("upper_stage:thrust_vac", 39.8e3)
        prob.set_val("first_stage:wing:root_chord", 5.72)
        prob.set_val("first_stage:wing:x_le_mac", 2.27)
        prob.run_model()
        data = check_partials_declared(prob, comp, method="fd", form="central", step=1e-6, out_stream=None)
        assert_check_partials(data, atol=1e-4, rtol=1e-4)
    prob = om.Problem(reports=False)
    comp = prob.model.add_subsystem("p", PlanformComp(n_panels=2), promotes=["*"])
    prob.setup(force_alloc_complex=True)
    prob.set_val("first_stage:wing:panels:root_chord", [6.0, 3.0])
    prob.set_val("first_stage:wing:panels:tip_chord", [3.0, 1.0])
    prob.set_val("first_stage:wing:panels:span", [4.0, 8.0])
    prob.set_val("first_stage:wing:panels:le_sweep", [60.0, 40.0])
    prob.run_model()
    data = check_partials_declared(prob, comp, method="fd", form="central", out_stream=None)
    assert_check_partials(data, atol=1e-5, rtol=1e-5)
