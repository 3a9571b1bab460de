"""Partials of every component that declares analytic or complex-step partials, each checked
once at the baseline design (cases/baseline.toml, as the model sets it up and converges
it), OpenAeroStruct's ``run_test`` pattern (tests/partials.py): check_partials against a
stated reference, then assert_check_partials with stated tolerances.

The components are taken by type from a set-up model (the Vehicle of
``build_vehicle_problem``; the upper stage from the run baseline Mission), so that renamed
options and variables do not touch this file. ``test_every_component_is_checked`` fails
when a component with such partials joins the model without a check here.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest

from partials import alone, declared_methods, reference_partials, run_partials_test
from tsto_mdo import names
from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.components.geometry import GeometryComp
from tsto_mdo.components.mass import FirstStageMass, TakeoffMass, UpperStageMass
from tsto_mdo.components.planform import PlanformComp
from tsto_mdo.components.propulsion import PropulsionComp
from tsto_mdo.components.upper_stage_trajectory import PMF, UpperStageTrajectory
from tsto_mdo.groups.mission import Mission, build_mission_problem
from tsto_mdo.groups.vehicle import build_vehicle_problem

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"
GUIDED = {"upper_stage.guidance": "optimal", "upper_stage.steering": []}  # cases/optimize_baseline_guided.toml

# complex-step partials (Eq. 2.9-2.32 in plain numpy) against central differences of a
# relative step 1e-6 and 1e-7 (truncation ~1e-12, roundoff ~1e-9 of the derivative); an
# input at 0 (the baseline's boat-tail, trailing-edge offsets) gets an absolute 1e-6.
# Measured (worst pair, relative to the finer reference): planform 2.5e-9, geometry 7.2e-8,
# upper-stage mass 2.8e-7, first-stage mass 1.6e-7; the references agree to 2.6e-7;
# take-off mass 3.6e-16 of the complex step
CS_VS_FD = dict(method="fd", steps=(1e-6, 1e-7), minimum_step=1e-6, converged_rtol=1e-6, converged_atol=1e-8,
                atol=1e-8, rtol=1e-6)
VEHICLE_CHECKS = {
    PlanformComp: CS_VS_FD,
    GeometryComp: CS_VS_FD,
    UpperStageMass: CS_VS_FD,
    FirstStageMass: CS_VS_FD,
    # W_TO = sum of its parts (Eq. 2.1, Fig. 2.6), analytic: complex step is exact
    TakeoffMass: dict(method="cs", atol=1e-12, rtol=1e-12),
}


@pytest.fixture(scope="module")
def vehicle():
    """The baseline Vehicle as build_vehicle_problem sets it up, with complex arrays for the
    complex-step checks, run (mass loop converged)."""
    prob = build_vehicle_problem(load_case(BASELINE))
    prob.setup(check=False, force_alloc_complex=True)
    prob.run_model()
    return prob


def _components(prob, cls):
    comps = [c for c in prob.model.system_iter(typ=cls, recurse=True)]
    assert comps, f"no {cls.__name__} in the model"
    return comps


@pytest.mark.parametrize("cls", list(VEHICLE_CHECKS), ids=lambda c: c.__name__)
def test_vehicle_component_partials(vehicle, cls):
    for comp in _components(vehicle, cls):
        run_partials_test(vehicle, comp, **VEHICLE_CHECKS[cls])


# Propulsion (Eq. 2.3-2.8): complex step inside w.r.t. mass flow, exit diameter and zeta_F;
# CEA, a black box, differenced centrally in O/F and pc at a relative 1e-4.
_CEA = ("mixture_ratio", "chamber_pressure")


def _is_cea(of, wrt):
    return wrt.rsplit(":", 1)[-1] in _CEA


@pytest.mark.parametrize("part", ["nozzle", "cea"])
def test_propulsion_partials(vehicle, part):
    """Both stages' engines. The nozzle relations (complex step inside) against central
    differences of a relative 1e-5 and 1e-6: the exit pressure is the root of Eq. 2.6,
    solved to 1e-13 in ln(pe/pc), so a step of 1e-7 would put 1e-6 of noise in the reference. The CEA columns against central differences of
    a relative 1e-3 and 3e-4 (CEA's equilibrium converges to ~1e-7 relative, so a step below
    ~1e-5 measures its noise): those two agree within 2e-3 of the largest entry of a pair (the
    exit pressure of the baseline is stationary in O/F, d pe / d(O/F) ~ 0.5 Pa of 43 kPa, so the
    tolerance has a part scaled by |pe| / |O/F|, ``scaled_atol``), and so does the component.
    Measured: nozzle partials within 2.7e-7 of the references (which agree to 2.9e-7); CEA
    columns within 2.7e-5 except the stationary pair (-0.52 Pa per unit O/F, its two
    references 3.7 % apart: 3.2e-6 of |pe| / |O/F|, CEA's convergence)."""
    for comp in _components(vehicle, PropulsionComp):
        if part == "nozzle":
            run_partials_test(vehicle, comp, method="fd", steps=(1e-5, 1e-6), converged_rtol=1e-6,
                              converged_atol=1e-9, atol=1e-9, rtol=1e-6, pairs=lambda of, wrt: not _is_cea(of, wrt))
            continue
        checked = run_partials_test(vehicle, comp, method="fd", steps=(1e-3, 3e-4), converged_rtol=2e-3,
                                    atol=0.0, rtol=2e-3, scaled_atol=1e-5, pairs=_is_cea)
        assert len(checked) >= 8


# ------------------------------------------------------------------------- upper stage
@pytest.fixture(scope="module")
def upper_stage_steps(baseline_mission):
    return alone(baseline_mission, UpperStageTrajectory)


def test_upper_stage_mass_fraction_partials(upper_stage_steps):
    """The trajectory's propellant mass fraction m_p / (m_p + m_dry + m_payload), analytic,
    at the baseline's masses, against central differences of a relative 1e-6 and 1e-7."""
    prob, comp = upper_stage_steps
    checked = run_partials_test(prob, comp, method="fd", steps=(1e-6, 1e-7), converged_rtol=1e-6,
                                atol=1e-12, rtol=1e-6, pairs=lambda of, wrt: of == PMF)
    assert len(checked) == 3


@pytest.fixture(scope="module")
def upper_stage_guided(baseline_mission):
    """The upper stage as the guided baseline's Mission builds it (guidance "optimal"), at
    the baseline Mission's staging state and masses."""
    guided = om.Problem(model=Mission(config=with_overrides(load_case(BASELINE), GUIDED)), reports=False)
    guided.setup(check=False)
    return alone(baseline_mission, UpperStageTrajectory, options_from=guided)


def test_upper_stage_guided_partials(upper_stage_guided):
    """Guidance "optimal": the sensitivities of the solved steering (envelope theorem and KKT,
    tsto_mdo/trajectory/upper_stage_sensitivity.py) of the two constraints of a guided
    optimisation against central differences of the whole solve (re-solved at each point),
    relative steps 1e-4 and 3e-5 of each input.

    Propellant remaining: the sensitivity within 1e-4 of both references plus 1e-6 of the
    remaining mass per relative change of the input (the staging downrange, on which the
    orbit does not depend: both sides ~1e-12 kg/m). Measured: within 6.4e-6 of the finer
    reference; the two references agree to 6.3e-7. Coast-floor margin: the floor binds at the baseline, the solve
    holds the coast on it, so its sensitivity is 0 and the re-solved margin moves by less
    than 1e-3 m (upper_stage_sensitivity.ACTIVE_MARGIN) over either step (measured: at most
    ~4e-5 m, the solve's own tolerance)."""
    from tsto_mdo.trajectory.upper_stage_sensitivity import ACTIVE_MARGIN
    prob, comp = upper_stage_guided
    assert comp.options["guidance"] == "optimal"
    rem, margin = (names.variable(k) for k in ("upper_stage.propellant_remaining_kg",
                                               "upper_stage.coast_floor_margin_km"))
    data = reference_partials(prob, comp, method="fd", steps=(1e-4, 3e-5))
    assert abs(prob.get_val(margin)[0]) < ACTIVE_MARGIN  # the floor binds
    y = abs(prob.get_val(rem)[0])
    checked = 0
    for (of, wrt), v in data.items():
        x = float(np.abs(prob.get_val(wrt)).max())
        if of == rem:
            for ref in v["J_fd"]:
                assert np.allclose(v["J_fwd"], ref, rtol=1e-4, atol=1e-6 * y / x), (wrt, v["J_fwd"], v["J_fd"])
            checked += 1
        elif of == margin:
            assert np.all(v["J_fwd"] == 0.0), wrt
            for h, ref in zip(v["steps"], v["J_fd"]):
                assert np.abs(ref).max() * 2 * h * x < ACTIVE_MARGIN, (wrt, h, ref)
            checked += 1
    assert checked == 24  # both constraints against the 12 inputs of the sensitivities


def test_upper_stage_ode_partials(baseline_mission):
    """UpperStageODE, the dynamics of the Dymos reference solve (Eq. 3.14-3.18, 3.24-3.25),
    analytic and diagonal per node, against central differences of a relative 1e-6 and 1e-7
    at 8 states sampled along the
    baseline upper stage's flight (its history: burns and coast), with the stage's vacuum
    thrust and mass flow (Dymos builds it with one node per collocation point). Measured:
    within 1.1e-8 of the references, which agree to 1.0e-8."""
    usd = pytest.importorskip("tsto_mdo.trajectory.upper_stage_dymos")  # needs Dymos
    from tsto_mdo.constants import R_EARTH
    from tsto_mdo.groups.mission import mission_histories
    h = mission_histories(baseline_mission).upper_stage.history
    idx = np.linspace(0, h.time.size - 1, 8).astype(int)
    prob = om.Problem(reports=False)
    comp = prob.model.add_subsystem("ode", usd.UpperStageODE(num_nodes=idx.size), promotes=["*"])
    prob.setup(force_alloc_complex=True)
    for name, val in (("r", R_EARTH + h.altitude[idx]), ("V", h.velocity[idx]), ("gamma", h.gamma[idx]),
                      ("m", h.mass[idx]), ("alpha", h.alpha[idx])):
        prob.set_val(name, val)
    thrust, flow = (names.variable(k) for k in ("upper_stage.thrust_vac_kN", "upper_stage.mass_flow_kg_s"))
    prob.set_val("thrust", baseline_mission.get_val(thrust, units="N"), units="N")
    prob.set_val("mass_flow", baseline_mission.get_val(flow, units="kg/s"), units="kg/s")
    prob.run_model()
    # gravity() (tsto_mdo/environment/gravity.py) takes real altitudes only: no complex step.
    # scaled_atol 1e-8: the roundoff of a central difference where a derivative is 0 (the
    # coast's alpha = 0: dV_dot/dalpha = -T sin(alpha)/m)
    checked = run_partials_test(prob, comp, method="fd", steps=(1e-6, 1e-7), converged_rtol=1e-5,
                                atol=0.0, rtol=1e-5, scaled_atol=1e-8)
    assert len(checked) >= 20


# ----------------------------------------------------------------------------- coverage
def _checked_here():
    return set(VEHICLE_CHECKS) | {PropulsionComp, UpperStageTrajectory}


def _model_class(comp):
    """The class that sets ``comp`` up (the Mission's discipline wrappers subclass it), or None
    for OpenMDAO's own (a BalanceComp)."""
    cls = next(k for k in type(comp).__mro__ if "setup" in vars(k))
    return cls if cls.__module__.startswith("tsto_mdo.") else None


def test_every_component_is_checked():
    """Every component of the baseline and guided Missions that declares analytic or
    complex-step partials has a check above (the first-stage flight block and the
    aerodynamics, finite differences only, are tests/test_trajectory_partials.py's)."""
    found = set()
    for overrides in ({}, GUIDED):
        prob = build_mission_problem(with_overrides(load_case(BASELINE), overrides))
        prob.final_setup()  # the partials some components declare in setup_partials
        for comp in prob.model.system_iter(typ=om.ExplicitComponent, recurse=True):
            if comp.pathname.startswith("_auto_ivc"):
                continue
            if declared_methods(comp) - {"fd"} and _model_class(comp) is not None:  # not OpenMDAO's own
                found.add(_model_class(comp))
    assert found, "no component declares analytic or complex-step partials"
    assert found <= _checked_here(), f"not checked: {sorted(k.__name__ for k in found - _checked_here())}"
    assert np.all([k in found for k in VEHICLE_CHECKS])  # the table names no absent class
