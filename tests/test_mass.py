"""Mass estimating relations (thesis section 2.3, Eq. 2.17-2.32, Table 2.1) and X-15 check."""
import numpy as np
import pytest
from openmdao.utils.assert_utils import assert_check_partials

from case_component import case_problem

from tsto_mdo.constants import FT_TO_M, LB_TO_KG, PSF_TO_PA
from tsto_mdo.physics import mass as m

# Thesis Table 2.4 "estimated" engine masses (Eq. 2.17) at published vacuum thrusts; the
# thrust sources are listed in tests/test_geometry.py (same table, same exclusions).
TABLE_2_4 = [("RD-120", 835.0, 947), ("RD-58M", 83.36, 120), ("Merlin 1D", 742.4, 847),
             ("RD-180", 4152.0, 4609), ("RD-191", 2090.0, 2330), ("RD-0124A", 294.3, 353),
             ("Rutherford", 25.8, 56), ("YF-100", 1339.0, 1507)]


@pytest.mark.parametrize("name, thrust_kN, mass", TABLE_2_4)
def test_engine_mass_table_2_4(name, thrust_kN, mass):
    assert m.engine_mass(thrust_kN * 1e3) == pytest.approx(mass, rel=0.01), name


def test_spot_values_of_the_propulsion_relations():
    assert m.thrust_structure_mass(531e3) == pytest.approx(135.405)  # Eq. 2.18
    assert m.tank_mass(10.0, "RP-1") == pytest.approx(121.6) and m.tank_mass(10.0, "LH2") == pytest.approx(90.9)
    # Eq. 2.20: only cryogens are insulated
    assert m.tank_insulation_mass(3.0, 2.0, "LOX") == pytest.approx(0.9765 * (np.pi * 6 + np.pi * 4))
    assert m.tank_insulation_mass(3.0, 2.0, "H2O2") == 0.0
    # Eq. 2.21 at D = 1 m
    assert m.intertank_mass(1.0, "first") == pytest.approx(5.4015 * np.pi * 3.2808**0.5169)
    assert m.intertank_mass(1.0, "upper") == pytest.approx(3.8664 * np.pi * 3.2808**0.6025)
    # Eq. 2.25 with F in N and p_c in bar: 100 kN at 100 bar -> 0.02 * 10000^0.71
    assert m.valve_mass(100e3, 10e6) == pytest.approx(0.02 * 1e4**0.71)
    assert m.avionics_mass(2.4, 18.0) == pytest.approx(0.25 * (246.76 + 1.3183 * 43.2))  # Eq. 2.26
    assert m.eps_mass(100.0) == pytest.approx(33.21)  # Eq. 2.27
    assert m.payload_adapter_mass(250.0) == pytest.approx(0.00478 * 250**1.013)  # Eq. 2.28


def test_pressurant_is_ideal_gas_filling_the_tanks():
    # Eq. 2.22 -> Eq. 2.23: the pressurant bottle volume is V_t p_t / p_pres * gamma / (1 - p_t/p_pres)
    r, g = m.PRESSURANT_GASES["helium"]
    gas = m.pressurant_gas_mass(20.0, 0.3e6, r, 300.0, g, 20e6)
    assert gas == pytest.approx(20.0 * 0.3e6 / (2077.1 * 300.0) * (5 / 3) / (1 - 0.015))
    v = m.pressurant_tank_volume(gas, r, 300.0, 20e6)
    assert v == pytest.approx(20.0 * 0.015 * (5 / 3) / 0.985)
    assert m.pressurant_tank_mass(v) == pytest.approx(115.3 * v + 3.0)  # Eq. 2.24
    with pytest.raises(ValueError, match="storage pressure"):
        m.pressurant_gas_mass(1.0, 2e6, r, 300.0, g, 1e6)


def test_roskam_relations_in_their_own_units():
    # Eq. 2.32 at W_TO = 100 000 lb: 129.1 * 100^0.66 lb
    assert m.landing_gear_mass(1e5 * LB_TO_KG) == pytest.approx(129.1 * 100**0.66 * LB_TO_KG)
    # Eq. 2.30: q_L 1000 psf, W_TO 50 000 lb, l/h 8
    w = m.fuselage_mass(1000 * PSF_TO_PA, 5e4 * LB_TO_KG, 16.0, 2.0)
    assert w == pytest.approx(11.03 * 10**0.245 * 50**0.98 * 8**0.61 * LB_TO_KG)
    # Eq. 2.29: unswept half chord (tan LE = 2(1-l)/(A(1+l))) leaves the bracket 1
    lam, ar = 0.25, 3.0
    sweep = np.arctan(2 * (1 - lam) / (ar * (1 + lam)))
    w = m.wing_mass(4e4 * LB_TO_KG, 6.0, 0.05, sweep, lam, ar, 400 * FT_TO_M**2)
    assert w == pytest.approx(3.08 * (6 * 4e4 / 0.05 * 1e-6) ** 0.593 * (3.75) ** 0.89 * 400**0.741 * LB_TO_KG)
    # Eq. 2.31 spot value (S_v 50 ft2, l_v 20 ft, M_H 1, unswept)
    w = m.vertical_tail_mass(4e4 * LB_TO_KG, 6.0, 50 * FT_TO_M**2, 1.0, 20 * FT_TO_M, 0.25, 1.5, 0.4, 0.0)
    inner = (4e4 * 6) ** 0.363 * 50**1.089 * 20**-0.726 * 1.25**0.217 * 1.5**0.337 * 1.4**0.363
    assert w == pytest.approx(0.19 * inner**1.014 * LB_TO_KG)
    with pytest.raises(ValueError, match="l_v"):
        m.vertical_tail_mass(1e4, 6.0, 5.0, 1.0, -1.0, 0.25, 1.5, 0.4, 0.0)


# X-15, thesis Table 2.9 (estimated column, kg). Inputs recovered from public data
# (the sources tagged below):
#   rocket thrust 60 000 lbf ("capable of developing 60,000 pounds of thrust", NASA Dryden
#   X-15 fact sheet [NASA-FS]) -> assumed to be the figure the thesis evaluated;
#   take-off weight 34 000 lb at launch [NASA-FS].
# Not recoverable from public data, so not tested: wing and fuselage (need n_ult, q_L,
# t/c, sweep and fuselage height of Roskam's data set), vertical tail (fin geometry) and
# the fuel system (tank volumes of the LOX/ammonia tanks).
X15_THRUST_N = 60000.0 / 0.2248089431
X15_TAKEOFF_KG = 34000.0 * LB_TO_KG
X15_THESIS = {"rocket_engine": 317.0, "thrust_structure": 67.0, "landing_gear": 568.0}


def test_x15_engine_and_thrust_structure_table_2_9():
    assert m.engine_mass(X15_THRUST_N) == pytest.approx(X15_THESIS["rocket_engine"], rel=0.05)
    assert m.thrust_structure_mass(X15_THRUST_N) == pytest.approx(X15_THESIS["thrust_structure"], rel=0.05)


@pytest.mark.xfail(strict=True, reason=(
    "Eq. 2.32 at the published 34 000 lb launch weight gives 601 kg, +5.9 % over the thesis's 568 kg; "
    "the thesis used ~31 300 lb (Roskam's figure, not public here). Reported miss."))
def test_x15_landing_gear_at_published_launch_weight():
    assert m.landing_gear_mass(X15_TAKEOFF_KG) == pytest.approx(X15_THESIS["landing_gear"], rel=0.05)


def test_dry_mass_factor_scales_every_row():
    kw = dict(thrust_vac_per_engine=40e3, engine_count=1, chamber_pressure=10e6, fuel_volume=1.0,
              oxidizer_volume=3.0, fuel_tank_length=1.2, fuel_tank_diameter=1.2, oxidizer_tank_length=1.9,
              oxidizer_tank_diameter=1.9, fuel="RP-1", oxidizer="H2O2", tank_pressure=0.3e6,
              pressurant_gas="helium", pressurant_temperature=300.0, pressurant_pressure=20e6,
              diameter=2.4, length=5.6)
    rows1, dry1 = m.upper_stage_breakdown(payload_mass=250.0, **kw)
    rows2, dry2 = m.upper_stage_breakdown(payload_mass=250.0, dry_mass_factor=1.04, **kw)
    assert tuple(rows1) == m.UPPER_STAGE_ROWS and dry1 == pytest.approx(sum(rows1.values()))
    assert dry2 == pytest.approx(1.04 * dry1)
    assert all(rows2[k] == pytest.approx(1.04 * rows1[k]) for k in rows1)


def _mass_problem(comp, values, config):
    prob = case_problem(config, comp)
    prob.setup(force_alloc_complex=True)
    for k, v in values.items():
        prob.set_val(k, v)
    prob.run_model()
    return prob


def test_partials_of_the_mass_components():
    from pathlib import Path

    from tsto_mdo.case import load_case
    from tsto_mdo.components.mass import FirstStageMass, TakeoffMass, UpperStageMass
    config = load_case(Path(__file__).resolve().parents[1] / "cases" / "baseline.toml")
    tanks = {"fuel_volume": 4.0, "oxidizer_volume": 18.0, "fuel_tank_length": 2.0, "fuel_tank_diameter": 2.0,
             "oxidizer_tank_length": 4.8, "oxidizer_tank_diameter": 2.4}
    fs = {f"first_stage:{k}": v for k, v in tanks.items()}
    fs.update({"first_stage:thrust_vac": 531e3, "vehicle:takeoff_mass": 43000.0, "first_stage:fuselage:length": 18.0,
               "first_stage:wing:area": 40.7, "first_stage:wing:aspect_ratio": 3.16, "first_stage:wing:taper_ratio": 0.25, "first_stage:wing:le_sweep": 0.785,
               "first_stage:wing:thickness_to_chord": 0.08, "first_stage:vertical_tail:area": 3.85, "first_stage:vertical_tail:aspect_ratio": 1.26,
               "first_stage:vertical_tail:taper_ratio": 0.4, "first_stage:vertical_tail:quarter_chord_sweep": 0.7,
               "first_stage:vertical_tail:arm": 1.35})
    us = {f"upper_stage:{k}": v / 4 for k, v in tanks.items()}
    us.update({"upper_stage:thrust_vac": 39.8e3})
    for comp, values in ((FirstStageMass(**FirstStageMass.case_options(config)), fs),
                         (UpperStageMass(**UpperStageMass.case_options(config)), us), (TakeoffMass(), {})):
        prob = _mass_problem(comp, values, config)
        data = prob.check_partials(method="fd", form="central", step=1e-6, step_calc="rel", out_stream=None)
        assert_check_partials(data, atol=1e-4, rtol=1e-4)
