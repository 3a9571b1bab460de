"""Upper-stage trajectory (thesis section 3.2): the guidance modes around the flight.

The flight itself (equations of motion, events, segments, delta-V budget) is
:mod:`tsto_mdo.trajectory.upper_stage_flight`; this module picks the burn-1 steering
(case key ``upper_stage.guidance``) and flies it:

* "steps": the case's angle-of-attack steps;
* "optimal": the linear-tangent law solved for every staging state
  (:mod:`tsto_mdo.trajectory.upper_stage_guidance`); :func:`fly_optimal_law` flies one
  law fixed, which the sensitivities of :mod:`tsto_mdo.trajectory.upper_stage_sensitivity`
  difference;
* "dymos": the optimal-control reference :mod:`tsto_mdo.trajectory.upper_stage_dymos`, an
  optional part (it needs dymos). It builds on the flight module, not on this one, so
  that the two do not import each other.

The names of the flight module are re-exported here: callers import the upper stage from
one place.
"""
from __future__ import annotations

import dataclasses
import math

from openmdao.api import AnalysisError

from ..case import CaseError
from ..physics.orbits import InPlaneState
from .states import StageThrust
from .upper_stage_flight import (  # noqa: F401  (re-exported)
    ATOL,
    GUIDANCE_MODES,
    HISTORY_DT,
    MASS_FLOOR_FRACTION,
    ORBIT_TOLERANCE,
    RTOL,
    UpperStageInputs,
    UpperStageResult,
    fly_from_state,
    inertial_staging,
    steering_end_gamma,
    target_inclination,
)
from .upper_stage_guidance import LinearTangentSteering, solve_linear_tangent


def optimal_law_flyer(inputs: UpperStageInputs):
    """(fly, theta_0): ``fly(law, history=False)`` flies burn 1 on ``law``, the coast
    (below the floor too: the margin is then negative) and burn 2 from the staging state of
    ``inputs``; theta_0 is the staging range angle the linear-tangent law refers to."""
    if inputs.coast_floor_altitude >= inputs.orbit_altitude:
        raise AnalysisError(f"upper stage guidance: the coast floor ({inputs.coast_floor_altitude / 1e3:.0f} km)"
                            f" is not below the target orbit ({inputs.orbit_altitude / 1e3:.0f} km): "
                            "no coast to its apogee can stay above it")
    state0, tri, m0, m_burnout = inertial_staging(inputs)
    common = dict(heading=tri.inertial_azimuth, inclination=inputs.orbit_inclination, triangle=tri,
                  t_offset=inputs.staging.time)

    def fly(law, history=False):
        return fly_from_state(state0, m0, m_burnout, inputs.thrust, inputs.orbit_altitude,
                              coast_floor_altitude=inputs.coast_floor_altitude, keep_history=history,
                              steering_law=law, floor_is_error=False, **common)
    return fly, state0.range_angle


def fly_optimal_law(inputs: UpperStageInputs, parameters, keep_history: bool = False) -> UpperStageResult:
    """The flight of ``inputs`` on the linear-tangent law of ``parameters`` (psi(0),
    psi(T_PITCH)) [rad] held fixed (not solved): the flight the inner solve evaluates."""
    fly, theta0 = optimal_law_flyer(inputs)
    return fly(LinearTangentSteering(float(parameters[0]), float(parameters[1]), theta0), history=keep_history)


def simulate_upper_stage(inputs: UpperStageInputs, keep_history: bool = True,
                         warm_start=None) -> UpperStageResult:
    """Fly the upper stage from the (Earth-relative) staging state to the target orbit (section 3.2).

    ``inputs.guidance`` picks the burn-1 steering: the steps, the linear-tangent law solved
    for this staging state (``warm_start``: a nearby flight's ``guidance_warm_start``, or
    (psi(0), psi(300 s)), to start the solve from; it changes the flights flown, not the
    answer beyond the solve's tolerance), or the Dymos optimal-control solution.
    """
    state0, tri, m0, m_burnout = inertial_staging(inputs)
    st = inputs.staging
    if inputs.guidance == "dymos":
        return fly_dymos_mode(state0, m0, m_burnout, inputs.thrust, inputs.orbit_altitude,
                              inputs.coast_floor_altitude, heading=tri.inertial_azimuth,
                              inclination=inputs.orbit_inclination, triangle=tri, t_offset=st.time)
    if inputs.guidance == "optimal":
        fly, theta0 = optimal_law_flyer(inputs)
        sol = solve_linear_tangent(fly, theta0, warm_start)
        res = sol.result
        if keep_history:  # the converged flight again, with its history
            res = fly(LinearTangentSteering(*sol.parameters, theta0), history=True)
        # a coast below the floor (no law could keep it) is not a valid flight to orbit
        reached = res.reached and sol.feasible
        return dataclasses.replace(res, reached=reached, steering_parameters=sol.parameters,
                                   guidance_flights=sol.flights, guidance_warm_start=sol.warm_start)
    # the steps: a coast below the floor, or a burn 1 into the ground (fixed steps cannot
    # steer away from it), is flown on and reported as a negative margin (an infeasible
    # design is a result), as the self-steering modes do with the coast
    res = fly_from_state(state0, m0, m_burnout, inputs.thrust, inputs.orbit_altitude,
                         inputs.steering_aoa, inputs.steering_duration, inputs.coast_floor_altitude,
                         keep_history, st.time, tri.inertial_azimuth, inputs.orbit_inclination, tri,
                         inputs.steering_end_gamma, floor_is_error=False, ground_is_error=False)
    return dataclasses.replace(res, reached=res.reached and res.coast_floor_margin >= 0.0)


def fly_dymos_mode(state: InPlaneState, m0: float, m_burnout: float, thrust: StageThrust,
                   orbit_altitude: float, coast_floor_altitude: float, **kwargs) -> UpperStageResult:
    """guidance = "dymos": the optimal-control reference of upper_stage_dymos.py (imported
    only here: it needs dymos, an optional dependency)."""
    try:
        from .upper_stage_dymos import fly_dymos
        res = fly_dymos(state, m0, m_burnout, thrust, orbit_altitude, coast_floor_altitude, **kwargs)
    except ModuleNotFoundError as exc:
        if exc.name not in (f"{__package__}.upper_stage_dymos", "dymos"):
            raise
        raise CaseError(f"upper_stage.guidance = \"dymos\" cannot run here: {exc} (it needs the Dymos "
                        "reference solver tsto_mdo/trajectory/upper_stage_dymos.py and the dymos "
                        "package, in the optional extra); use guidance = \"optimal\" or \"steps\"") from None
    if math.isnan(res.coast_floor_margin):  # the same definition as the other modes
        res = dataclasses.replace(res, coast_floor_margin=res.min_altitude - coast_floor_altitude)
    return res
