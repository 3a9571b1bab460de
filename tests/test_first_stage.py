"""First-stage trajectory (thesis section 3.1) on the real chain: vehicle model ->
aero tables -> trajectory. Thesis figures are copied here (Table 4.1-4.4, chapter 4-5)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import openmdao.api as om
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from case_component import case_problem

from tsto_mdo.case import Reentry, load_case, with_overrides
from tsto_mdo.components.first_stage_trajectory import FirstStageTrajectoryComp
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.constants import G0, R_EARTH
from tsto_mdo.reporting.tolerances import rel_tol
from tsto_mdo.trajectory.first_stage import simulate_first_stage
from tsto_mdo.trajectory.losses import tsiolkovsky_delta_v
from pathlib import Path

CASE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"

# Thesis Table 4.1 masses [kg] and Table 4.2 baseline first-stage budget [m/s]
TABLE_4_1 = dict(dry_mass=6998.0, propellant_mass=30000.0, upper_stage_mass=6558.0)
TABLE_4_2 = dict(flight_velocity=1768.3, gravity_loss=1297.9, aerodynamic_loss=243.7,
                 pressure_loss=138.7, steering_loss=7.1, total=3455.8)
GLIDING_RANGE_KM = 170.0  # chapter 5-6 text
ALTITUDE_AFTER_REENTRY_KM = 22.0
# Tables 4.2-4.4: sign of the change vs baseline of (flight velocity, aerodynamic loss)
SENSITIVITY_SIGNS = {
    "AR x1.25": (-1, -1),  # 1729.5 / 230.0
    "S x1.2": (-1, -1),  # 1744.0 / 224.3
    "sweep 35": (+1, +1),  # 1785.7 / 245.1
    "sweep 55": (-1, +1),  # 1727.4 / 253.7
}
# the model's sign differs from the thesis's: a strict xfail with the measured values
SENSITIVITY_MISSES = {
    "sweep 55": "known miss since Raymer's wave drag (its Mach/sweep factor, Eq. 12.45): the "
                "aerodynamic loss falls with 55 deg of sweep, 243.4 against 269.5 m/s (-26 m/s, "
                "measured with the model's masses), where the thesis's rises, 253.7 against "
                "243.7; the flight velocity falls as the thesis's does (1737.7 against 1783.6)",
}


@pytest.fixture(scope="module")
def config():
    return load_case(CASE)


@pytest.fixture(scope="module")
def baseline_inputs(config):
    """Real chain (aero, thrust, LE radius from the models) with the Table 4.1 masses."""
    return first_stage_inputs_from_case(config, **TABLE_4_1)


@pytest.fixture(scope="module")
def baseline(baseline_inputs):
    return simulate_first_stage(baseline_inputs)


# ----------------------------------------------------------------------------- identities
def test_tsiolkovsky_equals_flight_velocity_plus_losses(baseline):
    b = baseline.delta_v
    parts = (b.flight_velocity + b.gravity_loss + b.aerodynamic_loss + b.pressure_loss
             + b.steering_loss + b.other_loss)
    assert parts == pytest.approx(b.total, rel=5e-3)
    assert b.other_loss < 0.002 * b.total  # runway rolling friction is small


def test_total_is_isp_g0_ln_mass_ratio(baseline, baseline_inputs):
    inp = baseline_inputs
    m0 = inp.takeoff_mass
    mf = m0 - inp.propellant_mass
    assert baseline.staging_mass == pytest.approx(mf, rel=1e-9)
    assert baseline.delta_v.total == pytest.approx(inp.thrust.isp_vac * G0 * math.log(m0 / mf),
                                                   rel=5e-3)
    # Table 4.1 masses (43556 kg at take-off, 13556 kg at staging) and Isp 302 s:
    # 302 g0 ln(43556 / 13556) = 3457 m/s, the 3455.8 m/s total of Table 4.2 within its rounding
    assert float(tsiolkovsky_delta_v(302.0, 43556.0, 13556.0)) == pytest.approx(3457.0, abs=1.0)


def test_coast_energy_conserved_above_86_km(baseline):
    h = baseline.history
    m = (h.segment == "coast") & (h.altitude > 86e3)
    assert m.sum() > 10
    # specific energy for g = g0 (R/(R+h))^2 (Eq. 3.14), potential zero at sea level
    e = 0.5 * h.velocity[m] ** 2 + G0 * R_EARTH * h.altitude[m] / (R_EARTH + h.altitude[m])
    assert np.max(np.abs(e / e[0] - 1.0)) < 1e-4


def test_gamma_held_at_staging_angle(baseline, baseline_inputs):
    h = baseline.history
    m = h.segment == "ascent_hold"
    target = baseline_inputs.settings.staging_flight_path_angle_deg
    assert m.sum() > 10
    assert np.max(np.abs(np.degrees(h.gamma[m]) - target)) < 0.05
    assert math.degrees(baseline.staging.flight_path_angle) == pytest.approx(target, abs=0.05)


def test_heat_flux_tracked_in_reentry_phase_2(baseline_inputs):
    # The baseline's pull-out ends phase 1 about when the flux falls to 90 kW/m2 (no
    # phase 2 to speak of); a 300 kW/m2 reference gives a phase 2 of several seconds.
    st = dataclasses.replace(baseline_inputs.settings,
                             reentry=Reentry(reference_heat_flux_kW_m2=300.0))
    res = simulate_first_stage(dataclasses.replace(baseline_inputs, settings=st))
    h = res.history
    m = h.segment == "reentry_2"
    assert m.sum() >= 5
    assert h.time[m][-1] - h.time[m][0] > 2.0
    assert np.max(np.abs(h.heat_flux[m] / 300e3 - 1.0)) < 0.03
    # phase 2 modulates alpha between alpha of max L/D and alpha_max
    assert np.ptp(np.degrees(h.alpha[m])) > 1.0


def test_segments_in_order_and_landing(baseline):
    order = ["takeoff_run", "takeoff_climb", "ascent", "ascent_hold", "coast", "reentry_1",
             "turn", "glideback", "flare", "landing_run"]
    segs = [s for s in baseline.history.segments if s in order]
    assert segs == order
    assert baseline.history.velocity[-1] == pytest.approx(0.0, abs=1e-3)
    assert np.all(np.diff(baseline.history.time) >= 0.0)
    ret = baseline.ret
    assert 100.0 < ret["landing_ground_run_m"] < 3000.0
    assert 100.0 < ret["takeoff_ground_run_m"] < 3000.0


def test_max_ld_climb_cannot_lift_the_vehicle_at_the_screen_height(baseline, baseline_inputs):
    """Why the ascent floors the max-L/D alpha with the gamma-hold alpha (a departure from
    the thesis 3.1.2 text, which says max L/D alone raises gamma): at the screen height
    (~120 m/s) T sin(alpha_LD) + L(alpha_LD) is far below m g cos(gamma), so the literal law
    curves the path down (measured: 73 m below the runway). The floor only holds gamma
    until the speed suffices; it costs 1.5 m/s of staging velocity."""
    from tsto_mdo.environment.gravity import gravity_scalar
    h = baseline.history
    m = h.segment == "ascent"
    i = np.argmax(m)
    aero = baseline_inputs.aero
    a_ld = float(aero.alpha_max_ld(h.mach[i]))
    cl, _ = aero.coefficients(h.mach[i], a_ld)
    lift = h.thrust[i] * math.sin(math.radians(a_ld)) + cl * h.dynamic_pressure[i] * aero.s_ref
    weight_normal = h.mass[i] * gravity_scalar(h.altitude[i]) * math.cos(h.gamma[i])
    assert lift < 0.5 * weight_normal
    assert math.degrees(h.alpha[i]) > a_ld + 5.0  # the floor is active at the screen height
    assert np.all(np.diff(h.gamma[m]) > -1e-9)  # and gamma never decreases in the climb
    # once fast enough the law is the thesis's max-L/D alpha
    late = m & (h.mach > 0.7)
    assert np.allclose(np.degrees(h.alpha[late]), aero.alpha_max_ld(h.mach[late]), atol=1e-6)


def _level_turn(bank_deg=45.0, v=200.0, h0=10e3, mass=1.0e4, aoa_deg=10.0):
    """180 deg turn at constant speed and altitude: lift L cos(phi) = m g, drag ~ 0."""
    from tsto_mdo.aero.table import AeroTable
    from tsto_mdo.environment.atmosphere import atmosphere_scalar
    from tsto_mdo.environment.gravity import gravity_scalar
    from tsto_mdo.trajectory import first_stage as fs
    from tsto_mdo.trajectory.states import StageThrust
    rho, g = atmosphere_scalar(h0)[2], gravity_scalar(h0)
    s_ref, phi = 40.0, math.radians(bank_deg)
    cl_turn = mass * g / math.cos(phi) / (0.5 * rho * v * v * s_ref)
    alpha = np.arange(-10.0, 46.0, 1.0)
    mach = np.array([0.0, 5.0])
    cl = np.tile(cl_turn * alpha / aoa_deg, (2, 1))  # linear, exact at the grid node aoa_deg
    table = AeroTable(mach=mach, alpha_deg=alpha, cl=cl, cd=np.full_like(cl, 1e-9), s_ref=s_ref)
    inp = fs.FirstStageInputs(dry_mass=mass, propellant_mass=1.0, upper_stage_mass=0.0,
                              thrust=StageThrust(thrust_vac=1.0, mass_flow=1.0, exit_area=0.0,
                                                 quality_factor=1.0),
                              aero=table, nose_radius=0.05)
    f = fs._Flight(inp)
    y0 = np.zeros(fs.N_STATE)
    y0[fs.IH], y0[fs.IV], y0[fs.IM] = h0, v, mass
    f.segment("turn", 0.0, y0, 1000.0, [("heading", fs._ev(fs.IPSI, math.pi), 1)],
              mode="fixed", alpha=math.radians(aoa_deg), bank=phi)
    return f.history, v * v / (g * math.tan(phi)), v  # Eq. 3.10: m V^2 / r = L sin(phi)


def test_turn_geometry_level_turn():
    """Eq. 3.9-3.11 bookkeeping: a 180 deg level turn goes one turn radius downrange (at
    90 deg heading), comes back to its starting downrange and takes pi r / V
    (Omega = V / r)."""
    h, r, v = _level_turn()
    assert np.ptp(h.altitude) < 1e-3 * r and np.ptp(h.velocity) < 1e-6 * v
    assert h.heading.size > 5
    # circle: x = r sin(psi) at every sample, so the peak (psi = 90 deg) is one radius
    assert np.allclose(h.downrange, r * np.sin(h.heading), atol=1e-4 * r)
    assert h.downrange[-1] == pytest.approx(0.0, abs=1e-4 * r)
    assert h.time[-1] == pytest.approx(math.pi * r / v, rel=1e-5)


def test_baseline_turn_displacement_within_initial_radius(baseline):
    """The real turn decelerates (alpha 25 deg), so its radius shrinks: the downrange
    excursion stays below the radius at the turn start and the net displacement is
    positive (the first half flies faster than the way back) but smaller than it."""
    h = baseline.history
    m = h.segment == "turn"
    x, v, n = h.downrange[m], h.velocity[m], h.load_factor[m]
    # lift ~ body-normal force at the start: horizontal part L sin(phi)
    lift_acc = n[0] * G0 * math.cos(math.radians(25.0)) * math.sin(math.radians(45.0))
    r0 = v[0] ** 2 / lift_acc
    assert 0.0 < np.max(x) - x[0] < r0
    assert 0.0 < x[-1] - x[0] < np.max(x) - x[0]
    assert math.degrees(h.heading[m][-1]) == pytest.approx(180.0, abs=1e-6)


# ----------------------------------------------------------------------------- reproduction
def test_baseline_staging_velocity(baseline):
    # a known miss (1864.5 m/s) until the zero-lift drag build-up; now within tolerance
    assert baseline.staging.velocity == pytest.approx(TABLE_4_2["flight_velocity"],
                                                        rel=rel_tol("first_stage_delta_v.flight_velocity"))


# the aerodynamic loss was a known miss (198.2 m/s) until the zero-lift drag build-up
@pytest.mark.parametrize("loss", ["gravity_loss", "aerodynamic_loss", "pressure_loss"])
def test_baseline_losses(baseline, loss):
    tol = rel_tol(f"first_stage_delta_v.{loss}")
    assert getattr(baseline.delta_v, loss) == pytest.approx(TABLE_4_2[loss], rel=tol)


@pytest.mark.xfail(strict=True, reason="known miss: lands 12.0 km beyond the runway (re-entry at "
                   "157.3 km, glide starts at 183.5 km, effective glide 171.5 km vs 170; measured "
                   "since the drag rebuild, 19.5 km before). The staging velocity, 1784.9 m/s "
                   "(+17 m/s), explains ~3 km of it at the 0.18 km per m/s measured before the "
                   "rebuild; the rest is the glide's start. optimize_baseline.toml finds a "
                   "design that returns.")
def test_baseline_returns_to_runway(baseline):
    assert baseline.ret["returns_to_runway"] is True
    assert baseline.ret["downrange_at_landing_km"] <= 0.0


def test_baseline_effective_gliding_range(baseline):
    assert baseline.ret["effective_gliding_range_km"] == pytest.approx(
        GLIDING_RANGE_KM, rel=rel_tol("effective_gliding_range_km"))


def test_baseline_altitude_after_reentry(baseline):
    assert baseline.ret["altitude_after_reentry_km"] == pytest.approx(
        ALTITUDE_AFTER_REENTRY_KM, rel=rel_tol("altitude_retained_after_reentry_km"))


# ------------------------------------------------- the thesis's literal section 2.4.2 reading
def test_zero_lift_hold_is_refused_with_its_pointer():
    """The investigation case that held the subsonic C_D0 above M 1 (thesis 2.4.2 read
    literally) is gone with its key: the build-up computes friction at every Mach."""
    from tsto_mdo.case import CaseError
    with pytest.raises(CaseError, match=r"aero.supersonic_friction_hold' was removed: .*"
                       r"tsto_mdo.aero.drag_buildup"):
        with_overrides(load_case(CASE), {"aero.supersonic_friction_hold": "zero_lift"})
    assert not (CASE.parent / "investigations" / "baseline_zero_lift_hold.toml").exists()


# ----------------------------------------------------------------------------- sensitivities
def _planform_overrides(config, name):
    p = config.first_stage.wing.panels[0]
    pre = "first_stage.wing.panels[0]."
    if name == "AR x1.25":  # span up, chords down, area and sweep fixed
        k = math.sqrt(1.25)
        return {pre + "span_m": p.span_m * k, pre + "root_chord_m": p.root_chord_m / k,
                pre + "tip_chord_m": p.tip_chord_m / k}
    if name == "S x1.2":  # all lengths scaled, aspect ratio fixed
        k = math.sqrt(1.2)
        return {pre + "span_m": p.span_m * k, pre + "root_chord_m": p.root_chord_m * k,
                pre + "tip_chord_m": p.tip_chord_m * k}
    return {pre + "le_sweep_deg": float(name.split()[1])}


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=SENSITIVITY_MISSES[n]))
    if n in SENSITIVITY_MISSES else n for n in SENSITIVITY_SIGNS])
def test_planform_sensitivity_signs(config, name):
    base = simulate_first_stage(first_stage_inputs_from_case(config)).delta_v
    var_cfg = with_overrides(config, _planform_overrides(config, name))
    var = simulate_first_stage(first_stage_inputs_from_case(var_cfg)).delta_v
    sign_fv, sign_aero = SENSITIVITY_SIGNS[name]
    assert np.sign(var.flight_velocity - base.flight_velocity) == sign_fv
    assert np.sign(var.aerodynamic_loss - base.aerodynamic_loss) == sign_aero


# ----------------------------------------------------------------------------- robustness
def test_too_little_propellant_is_an_analysis_error(baseline_inputs):
    # 300 kg burns ~1.7 s: out of propellant on the runway
    with pytest.raises(om.AnalysisError, match="segment 'takeoff_run': burn-out"):
        simulate_first_stage(dataclasses.replace(baseline_inputs, propellant_mass=300.0))
    # 1500 kg gets airborne but not to the staging angle
    with pytest.raises(om.AnalysisError, match="segment 'ascent': burn-out before the staging"):
        simulate_first_stage(dataclasses.replace(baseline_inputs, propellant_mass=1500.0))
    # 3000 kg gets airborne and to staging, but falls short of the re-entry pull-out
    with pytest.raises(om.AnalysisError, match="segment '.*': the vehicle hits the ground"):
        simulate_first_stage(dataclasses.replace(baseline_inputs, propellant_mass=3000.0))


def test_glideback_stall_names_the_segment_and_its_start(baseline_inputs):
    """A re-entry load limit of 4 g with the model's dry mass: the pull-out bottoms out low
    and fast, the turn ends in a zoom climb (measured 59 deg at 154 m/s) and the glide at
    max L/D then runs out of speed; the error says where and from what state. (The scenario
    until the drag rebuild, alpha_max 30 deg and pull-out M 2.5, now flies: the staging
    speed, ~80 m/s lower, no longer gives the turn the energy for an ~85 deg zoom.)"""
    st_ = baseline_inputs.settings
    re_ = dataclasses.replace(st_.reentry, max_load_factor=4.0)
    inp = dataclasses.replace(baseline_inputs, dry_mass=6982.0,
                              settings=dataclasses.replace(st_, reentry=re_))
    with pytest.raises(om.AnalysisError, match=r"segment 'glideback': the vehicle stalls .* "
                       r"began at V = 1\d\d m/s, flight-path angle [4-7]\d deg"):
        simulate_first_stage(inp)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(angle=st.floats(60.0, 85.0), prop_factor=st.floats(0.8, 1.2))
def test_property_completes_or_raises(baseline_inputs, angle, prop_factor):
    st_ = dataclasses.replace(baseline_inputs.settings, staging_flight_path_angle_deg=angle)
    inp = dataclasses.replace(baseline_inputs, settings=st_,
                              propellant_mass=baseline_inputs.propellant_mass * prop_factor)
    try:
        res = simulate_first_stage(inp)
    except om.AnalysisError as exc:
        assert "segment" in str(exc)
    else:
        vals = [v for v in res.ret.values() if not isinstance(v, bool)]
        assert np.all(np.isfinite(vals))
        assert np.all(np.isfinite(list(res.delta_v.as_dict().values())))
        assert math.degrees(res.staging.flight_path_angle) == pytest.approx(angle, abs=0.05)


# ----------------------------------------------------------------------------- component
def _component(config, inp) -> om.Problem:
    """The component as the mission builds it (options from the case by ``case_options``, its
    case inputs' defaults from the case), set up and fed the values of ``inp``."""
    comp = FirstStageTrajectoryComp(**FirstStageTrajectoryComp.case_options(config))
    prob = case_problem(config, comp, name="fs")
    prob.setup()
    for k, v in {"first_stage:dry_mass": inp.dry_mass, "first_stage:propellant_mass": inp.propellant_mass,
                 "upper_stage:total_mass": inp.upper_stage_mass, "first_stage:thrust_vac": inp.thrust.thrust_vac,
                 "first_stage:mass_flow": inp.thrust.mass_flow, "first_stage:exit_area": inp.thrust.exit_area,
                 "first_stage:quality_factor": inp.thrust.quality_factor, "aero:reference_area": inp.aero.s_ref,
                 "first_stage:wing:le_radius": inp.nose_radius, "aero:CL": inp.aero.cl,
                 "aero:CD": inp.aero.cd, "aero:CD_plume_relief": inp.aero.extra["cd_plume_relief"]}.items():
        prob.set_val(k, v)
    return prob


def test_component_matches_simulation(config, baseline_inputs, baseline):
    prob = _component(config, baseline_inputs)
    prob.run_model()
    assert prob.get_val("staging:velocity")[0] == pytest.approx(baseline.staging.velocity, rel=1e-9)
    assert prob.get_val("return:downrange_at_landing", units="km")[0] == pytest.approx(
        baseline.ret["downrange_at_landing_km"], rel=1e-9)
    # finite-difference partial of the staging velocity w.r.t. propellant is positive
    j = prob.compute_totals(of=["staging:velocity"], wrt=["first_stage:propellant_mass"])
    assert j[("staging:velocity", "first_stage:propellant_mass")][0, 0] > 0.0


def test_a_case_trajectory_key_reaches_the_option_and_the_flight(config, baseline_inputs, baseline):
    """``trajectory.reentry.max_load_factor`` set in a case is the component's option
    ``reentry_max_load_factor`` (case_options), and the flight holds it: the load-limited return
    (tsto_mdo.case.Reentry) lowers alpha wherever the pull-out would pull more, so the peak
    load factor, 18 g free (tests/test_load_limit.py), is the 10 g cap to 0.1 % (the
    tolerance of tests/test_load_limit.py's history check)."""
    capped = with_overrides(config, {"trajectory.reentry.max_load_factor": 10.0})
    prob = _component(capped, baseline_inputs)
    assert prob.model.fs.options["reentry_max_load_factor"] == 10.0
    prob.run_model()
    assert baseline.ret["max_load_factor"] > 15.0  # the cap binds
    assert prob.get_val("return:max_load_factor")[0] == pytest.approx(10.0, rel=1e-3)
