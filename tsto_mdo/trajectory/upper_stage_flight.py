"""Upper-stage flight from staging to a circular orbit (thesis section 3.2): the equations,
the events and the segments, for any burn-1 steering (steps or a law). The guidance
modes that choose the steering are in :mod:`tsto_mdo.trajectory.upper_stage`.

Frames (every velocity below says which one it is in):

* The staging state (:class:`~tsto_mdo.trajectory.states.StagingState`) is Earth-relative:
  speed and flight-path angle over the ground, ground track along the relative launch
  azimuth of Fig. 3.7 (the first stage flies a non-rotating Earth, section 3.1).
* The upper stage flies in the inertial frame, in the plane of the target orbit. The
  velocity triangle of Fig. 3.7 (:func:`tsto_mdo.physics.orbits.staging_to_inertial`)
  adds the Earth-rotation velocity (Eq. 3.22) to the staging velocity and resolves it
  along the inertial launch azimuth (Eq. 3.23). ``V`` and ``gamma`` of this module,
  its history and its delta-V budget are *inertial*, in that plane. The part of the
  inertial staging velocity normal to the plane is reported (``cross_track_velocity``)
  with the yaw cost of removing it, outside the planar budget.

Equations of motion (planar, spherical Earth, no aerodynamics, constant mass flow and
vacuum thrust), state (r, theta, V, gamma, m):

    dr/dt     = V sin(gamma)
    dtheta/dt = V cos(gamma) / r
    dV/dt     = T cos(alpha)/m - g sin(gamma)                            (Eq. 3.24)
    dgamma/dt = T sin(alpha)/(m V) - (g/V - V/r) cos(gamma)               (Eq. 3.25 + centripetal)
    dm/dt     = -mdot

with g = g0 (R_E/r)^2 (Eq. 3.14). Eq. 3.25 as printed omits the centripetal term
(V^2/r) cos(gamma): without it gamma can only fall and no orbit exists, so it is
included here. The osculating elements use mu = g0 R_E^2, the parameter of the same
gravity field, so a coast conserves them exactly.

Flight: constant angle-of-attack steps (alpha, duration) flown from staging, alpha = 0
after them; a step may also end at a located event "flight-path angle = gamma_end",
reached from the side the step starts on (whichever of that and its duration comes first;
a step starting at its end angle is skipped), so that a pitch-over stops at the same
attitude for any staging state; burn 1 ends at the located event "osculating apogee = target radius";
coast to apogee (gamma = 0); burn 2 circularises at constant altitude: alpha holds
gamma = 0 (sin alpha = m (g - V^2/r) / T, limited to 60 deg) and the burn ends at the
located event "orbit energy = that of the circular target orbit", which at r = r_t,
gamma = 0 means perigee = apogee = target. The thesis flies burn 2 at alpha = 0; with
the baseline's low thrust/weight a long alpha = 0 burn from apogee sinks below the
target, after which the perigee (never above the current radius) cannot reach it. The
small alpha of the hold (shrinking to 0 as V reaches circular speed) is steering loss.
``reached`` = propellant remaining >= 0 and apogee, perigee within 5 km of the target. If the real propellant runs out, the burn continues on virtual
propellant (mass below dry + payload) and the deficit is reported as a negative
propellant remaining, smooth in the inputs; ``reached`` is then False.

Guidance (case key ``upper_stage.guidance``): "steps" flies burn 1 on the steps above;
"optimal" on a linear-tangent pitch law whose two parameters are solved for every staging
state, least propellant with the coast kept above the floor
(:mod:`tsto_mdo.trajectory.upper_stage_guidance`; its trial flights fly on below the floor
so that the margin ``coast_floor_margin`` is smooth); "dymos" hands the whole flight to
the optimal-control reference ``tsto_mdo.trajectory.upper_stage_dymos.fly_dymos``.
Coast and burn 2 are the same code in every mode.

Delta-V budget (Eq. 3.15-3.18 without aerodynamic and pressure terms), all inertial:

    ideal  = int T/m dt (burns)             = Isp g0 ln(m0/mf)          (Eq. 3.15)
    gravity = int g sin(gamma) dt over the whole flight, burns AND coast (Eq. 3.16)
    steering = int T (1 - cos alpha)/m dt (burns)                       (Eq. 3.18)
    flight velocity = V(orbit insertion) - V(staging), inertial in-plane speeds

Integrating dV/dt from staging to insertion gives ideal = flight + gravity + steering
exactly (the coast's speed loss is gravity loss by this definition; it is also reported
alone as ``gravity_loss_coast``). The losses are integrated as ODE states with the rate
functions of :mod:`tsto_mdo.trajectory.losses`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from openmdao.api import AnalysisError

from ..constants import G0, R_EARTH
from ..physics.checks import require_positive
from ..physics.orbits import (
    MU_EQ314,
    InPlaneState,
    VelocityTriangle,
    apsides_scalar,
    apsis_crossing,
    sso_inclination,
    staging_to_inertial,
    velocity_triangle,
    yaw_loss_estimate,
)
from . import upper_stage_kernel as usk
from .flight_kernel import call_compiled
from .history import History
from .losses import (
    DeltaVBudget,
    tsiolkovsky_delta_v,
)
from .states import StageThrust, StagingState
from .upper_stage_equations import SIN_HOLD_MAX  # noqa: F401  (re-exported)

# Integration tolerances: tight, so that event times and hence the propellant remaining
# are smooth to ~1e-9 relative, which finite-difference partials need.
RTOL = 1e-10
ATOL = np.array([1e-4, 1e-13, 1e-7, 1e-12, 1e-7, 1e-7, 1e-7, 1e-7])
MASS_FLOOR_FRACTION = 0.1  # virtual propellant may burn the mass down to this x (dry + payload)
HISTORY_DT = 2.0  # history sample spacing [s]
HOLD = object()  # burn-2 steering marker: alpha that holds gamma (constant-altitude burn)
ORBIT_TOLERANCE = 5e3  # apogee and perigee within this of the target count as reached [m]
GUIDANCE_MODES = ("steps", "optimal", "dymos")


@dataclass(frozen=True)
class UpperStageInputs:
    """Everything the upper-stage flight needs (SI, angles in rad); no OpenMDAO."""
    dry_mass: float  # [kg]
    propellant_mass: float  # [kg]
    payload_mass: float  # [kg]
    thrust: StageThrust  # vacuum thrust and mass flow are used
    staging: StagingState  # Earth-relative
    orbit_altitude: float  # target circular orbit altitude [m]
    orbit_inclination: float  # [rad]
    launch_latitude: float  # [rad]
    steering_aoa: tuple[float, ...] = ()  # angle of attack of each step [rad]
    steering_duration: tuple[float, ...] = ()  # duration of each step [s], flown from staging
    # flight-path angle ending each step early [rad], NaN = none (empty = none for all steps)
    steering_end_gamma: tuple[float, ...] = ()
    northbound: bool = True  # launch azimuth solution of Eq. 3.23
    # the coast may not fall below this [m]: an AnalysisError with "steps", a constraint
    # of the solve with "optimal" (its margin is reported)
    coast_floor_altitude: float = 80e3
    # burn-1 steering: "steps" (the steps above), "optimal" (linear-tangent law solved per
    # flight, upper_stage_guidance.py) or "dymos" (optimal control, upper_stage_dymos.py)
    guidance: str = "steps"

    def __post_init__(self):
        if self.guidance not in GUIDANCE_MODES:
            raise ValueError(f"guidance = {self.guidance!r}: allowed values are {', '.join(GUIDANCE_MODES)}")
        if self.guidance != "steps" and self.steering_aoa:
            raise ValueError(f"guidance = {self.guidance!r} chooses its own steering: give no steering "
                             f"steps ({len(self.steering_aoa)} given)")
        require_positive("dry_mass", self.dry_mass)
        require_positive("propellant_mass", self.propellant_mass)
        if not self.payload_mass >= 0.0:
            raise ValueError(f"payload_mass = {self.payload_mass} kg must be >= 0")
        require_positive("thrust.thrust_vac", self.thrust.thrust_vac)
        require_positive("thrust.mass_flow", self.thrust.mass_flow)
        require_positive("orbit_altitude", self.orbit_altitude)
        if len(self.steering_aoa) != len(self.steering_duration):
            raise ValueError(f"steering_aoa ({len(self.steering_aoa)} steps) and steering_duration "
                             f"({len(self.steering_duration)} steps) must have the same length")
        for k, (a, d) in enumerate(zip(self.steering_aoa, self.steering_duration)):
            if not abs(a) <= 0.5 * math.pi:
                raise ValueError(f"steering step {k}: angle of attack {math.degrees(a)} deg outside [-90, 90] deg")
            if not d >= 0.0:
                raise ValueError(f"steering step {k}: duration {d} s must be >= 0")
        if self.steering_end_gamma and len(self.steering_end_gamma) != len(self.steering_aoa):
            raise ValueError(f"steering_end_gamma ({len(self.steering_end_gamma)} steps) must be empty "
                             f"or as long as steering_aoa ({len(self.steering_aoa)} steps)")
        for k, g in enumerate(self.steering_end_gamma):
            if not (math.isnan(g) or abs(g) <= 0.5 * math.pi):
                raise ValueError(f"steering step {k}: end flight-path angle {math.degrees(g)} deg "
                                 "outside [-90, 90] deg")
        if not abs(self.staging.flight_path_angle) <= 0.5 * math.pi:
            raise ValueError(f"staging flight-path angle {math.degrees(self.staging.flight_path_angle)} "
                             "deg outside [-90, 90] deg")
        require_positive("staging.velocity", self.staging.velocity)

    @classmethod
    def from_case(cls, config, staging: StagingState, thrust: StageThrust, dry_mass: float,
                  propellant_mass: float | None = None) -> UpperStageInputs:
        """Inputs from a case config plus the vehicle-model figures (dry mass, thrust)."""
        mission, upper = config.mission, config.upper_stage
        return cls(dry_mass=dry_mass,
                   propellant_mass=upper.propellant_mass_kg if propellant_mass is None else propellant_mass,
                   payload_mass=mission.payload_mass_kg, thrust=thrust, staging=staging,
                   orbit_altitude=mission.orbit_altitude_km * 1e3,
                   orbit_inclination=target_inclination(mission),
                   launch_latitude=math.radians(mission.launch_site.latitude_deg),
                   steering_aoa=tuple(math.radians(s.aoa_deg) for s in upper.steering),
                   steering_duration=tuple(s.duration_s for s in upper.steering),
                   steering_end_gamma=steering_end_gamma(upper.steering),
                   northbound=mission.launch_heading == "north",
                   coast_floor_altitude=upper.coast_floor_altitude_km * 1e3, guidance=upper.guidance)


def steering_end_gamma(steps) -> tuple[float, ...]:
    """Per-step end flight-path angle [rad] of case ``upper_stage.steering`` (NaN = none)."""
    return tuple(math.nan if s.end_flight_path_angle_deg == "none"
                 else math.radians(s.end_flight_path_angle_deg) for s in steps)


def target_inclination(mission) -> float:
    """Orbit inclination [rad] of a case's ``mission``: SSO (Eq. 3.20-3.21) or the given degrees."""
    if mission.orbit_inclination_deg == "sso":
        return sso_inclination(mission.orbit_altitude_km * 1e3)
    return math.radians(mission.orbit_inclination_deg)


@dataclass(frozen=True)
class UpperStageResult:
    reached: bool  # remaining >= 0 and apogee, perigee within ORBIT_TOLERANCE of the target
    apogee_altitude: float  # orbit achieved [m]: at insertion, or at real burnout if short
    perigee_altitude: float
    inclination: float  # plane flown [rad] (= target in the planar model)
    propellant_remaining: float  # [kg], negative = deficit burned as virtual propellant
    propellant_mass_fraction: float  # propellant / (propellant + dry + payload)
    budget: DeltaVBudget  # inertial, see module docstring
    ideal_delta_v_rocket: float  # Isp g0 ln(m0 / m_end) (Eq. 3.15), closed form
    gravity_loss_coast: float  # part of budget.gravity_loss spent coasting [m/s]
    insertion_apogee_altitude: float  # at the end of burn 2 (virtual propellant included) [m]
    insertion_perigee_altitude: float
    burn1_duration: float  # [s]
    coast_duration: float
    burn2_duration: float
    initial_state: InPlaneState
    triangle: VelocityTriangle
    yaw_loss_estimate: float  # cost of nulling the cross-track staging velocity [m/s], not in budget
    staging_time: float  # [s] since brake release: history times are offset by it
    rhs_evaluations: int
    min_altitude: float = math.nan  # lowest altitude of the coast to apogee [m]
    coast_floor_margin: float = math.nan  # min_altitude - coast floor [m], < 0 only if flown on below it
    # guidance "optimal": the solved (psi(0), psi(300 s)) [rad] of the linear-tangent law, else ()
    steering_parameters: tuple = ()
    guidance_flights: int = 0  # flights the "optimal" solve flew (0 for steps)
    # the solve's WarmStart (upper_stage_guidance.py): pass it to the next nearby flight
    guidance_warm_start: object = field(default=None, compare=False)
    cutoff_flight_path_angle: float = math.nan  # at the end of burn 1 [rad]
    history: History | None = field(default=None, compare=False)

    @property
    def cross_track_velocity(self) -> float:
        return self.initial_state.cross_track_velocity

    def delta_v_dict(self) -> dict:
        """Summary ``upper_stage.delta_v_m_s`` (docs/summary_json.md)."""
        b = self.budget
        return {"flight_velocity": b.flight_velocity, "gravity_loss": b.gravity_loss,
                "steering_loss": b.steering_loss, "total": b.total}

    def orbit_dict(self) -> dict:
        """Summary ``upper_stage.orbit`` (docs/summary_json.md)."""
        return {"apogee_altitude_km": self.apogee_altitude / 1e3,
                "perigee_altitude_km": self.perigee_altitude / 1e3,
                "inclination_deg": math.degrees(self.inclination), "reached": bool(self.reached)}


class _Flight:
    """One flight: the compiled segments (upper_stage_kernel), events, bookkeeping."""

    def __init__(self, thrust_vac, mass_flow, r_target, m_burnout, keep_history, t_offset, heading):
        self.thrust_vac, self.mass_flow = thrust_vac, mass_flow
        self.r_target, self.m_burnout = r_target, m_burnout
        self.m_floor = MASS_FLOOR_FRACTION * m_burnout
        self.keep_history, self.t_offset, self.heading = keep_history, t_offset, heading
        self.nfev = 0
        self.burnout = None  # the state where the real propellant ran out
        self.history = History() if keep_history else None

    def parameters(self, alpha, thrust) -> np.ndarray:
        """The kernel's segment parameters of a steering: a constant alpha, HOLD or a
        linear-tangent law (an object with pitch0, pitch1, range_angle0)."""
        par = np.zeros(usk.N_PAR)
        par[usk.P_THRUST], par[usk.P_MDOT] = thrust, self.mass_flow
        if alpha is HOLD:
            par[usk.P_MODE] = usk.MODE_HOLD
        elif callable(alpha):
            if not all(hasattr(alpha, a) for a in ("pitch0", "pitch1", "range_angle0")):
                raise TypeError(f"steering law {alpha!r}: the flight flies the linear-tangent law "
                                "(upper_stage_guidance.LinearTangentSteering) only")
            par[usk.P_MODE] = usk.MODE_LAW
            par[usk.P_PITCH0], par[usk.P_PITCH1], par[usk.P_THETA0] = alpha.pitch0, alpha.pitch1, alpha.range_angle0
        else:
            par[usk.P_MODE], par[usk.P_ALPHA] = usk.MODE_CONST, alpha
        return par

    def integrate(self, label, alpha, thrust, t0, y0, t_max, events) -> Segment:
        """One segment to its first terminal event (``events``: rows of the kernel's event
        table, :func:`_event`)."""
        par = self.parameters(alpha, thrust)
        status, t, y, count, t_ev, y_ev, steps, nfev = call_compiled(
            usk.fly_segment, par, float(t0), np.asarray(y0, float), float(t_max), RTOL, ATOL,
            np.array(events, float), self.keep_history)
        self.nfev += int(nfev)
        if status == usk.ST_STEP_TOO_SMALL:
            raise AnalysisError(f"upper stage: integration failed during {label}: the required step "
                                "size is less than the spacing between numbers")
        if status == usk.ST_ROOT:
            raise AnalysisError(f"upper stage: an event of {label} could not be located")
        if self.keep_history and t > t0:
            self._record(label, par, thrust, t0, t, steps)
        return Segment(float(t), y, count, t_ev, y_ev)

    def _record(self, label, par, thrust, t0, t1, steps):
        """History samples every HISTORY_DT of the segment, on the steps' interpolants."""
        n = max(2, int(math.ceil((t1 - t0) / HISTORY_DT)) + 1)
        tt = np.linspace(t0, t1, n)
        yy, alphas = usk.history(par, steps, tt)
        zero = np.zeros(n)
        self.history.append(label, time=tt + self.t_offset, altitude=yy[0] - R_EARTH,
                            velocity=yy[2], gamma=yy[3], downrange=R_EARTH * yy[1], mass=yy[4],
                            alpha=alphas, mach=zero, dynamic_pressure=zero,
                            load_factor=np.full(n, thrust) / (yy[4] * G0), heat_flux=zero,
                            heading=np.full(n, self.heading), thrust=np.full(n, thrust))

    def burn_events(self, ground_is_error: bool = True):
        """Ground (terminal unless flown through) and mass floor (terminal), real burnout
        (recorded only)."""
        return [_event(usk.EV_STATE, 0, R_EARTH, -1, ground_is_error),
                _event(usk.EV_STATE, 4, self.m_floor, -1, True),
                _event(usk.EV_STATE, 4, self.m_burnout, -1, False)]

    def check_burn(self, seg, label, ground_is_error: bool = True):
        if seg.count[-1] and self.burnout is None:
            self.burnout = seg.y_events[-1]
        if seg.count[-3] and ground_is_error:
            raise AnalysisError(f"upper stage hits the ground during {label} (t = {seg.t_events[-3]:.1f} s "
                                "after staging): the staging state cannot be flown")
        if seg.count[-2]:
            raise AnalysisError(
                f"upper stage: time cap during {label}: virtual propellant burned down to "
                f"{MASS_FLOOR_FRACTION:.0%} of dry + payload mass without reaching the orbit")


@dataclass(frozen=True)
class Segment:
    """A flown segment: its end, and per event its count and first occurrence."""
    t: float
    y: np.ndarray
    count: np.ndarray
    t_events: np.ndarray
    y_events: np.ndarray

    def hit(self, k: int) -> bool:
        return bool(self.count[k])


def _event(kind, index, value, direction, terminal) -> tuple:
    """A row of the kernel's event table (upper_stage_kernel: E_KIND ... E_TERMINAL)."""
    return (kind, index, value, direction, 1.0 if terminal else 0.0)


GAMMA_END_TOL = 1e-9  # a step starting this close to its end angle [rad] is skipped


def _gamma_event(gamma_end, gamma_start):
    """Terminal event: the flight-path angle reaches ``gamma_end`` from the side it
    started on (``gamma_start``), so a step starting just past the angle does not end on
    rounding; the caller skips a step that starts at its end angle."""
    return _event(usk.EV_STATE, 3, gamma_end, -1 if gamma_start > gamma_end else 1, True)


def _apogee_event(r_t):
    """Terminal event: the osculating apogee reaches r_t (physics.orbits.apsis_crossing)."""
    return _event(usk.EV_APSIS, 0, r_t, 1, True)


def inertial_staging(inputs: UpperStageInputs):
    """(inertial in-plane staging state, velocity triangle, m0, m_burnout) of ``inputs``: the
    Fig. 3.7 conversion every guidance mode starts from."""
    st = inputs.staging
    if st.altitude < 0.0:
        raise AnalysisError(f"upper stage: staging altitude {st.altitude / 1e3:.2f} km is below the "
                            "ground (must be >= 0)")
    try:
        tri = velocity_triangle(inputs.orbit_altitude, inputs.orbit_inclination, inputs.launch_latitude,
                                northbound=inputs.northbound)
    except ValueError as exc:
        raise AnalysisError(f"upper stage: {exc}") from None
    state0 = staging_to_inertial(st.altitude, st.velocity, st.flight_path_angle, st.downrange, tri)
    m_burnout = inputs.dry_mass + inputs.payload_mass
    return state0, tri, m_burnout + inputs.propellant_mass, m_burnout


def fly_from_state(state: InPlaneState, m0: float, m_burnout: float, thrust: StageThrust,
                   orbit_altitude: float, steering_aoa: Sequence[float] = (),
                   steering_duration: Sequence[float] = (), coast_floor_altitude: float = 80e3,
                   keep_history: bool = True, t_offset: float = 0.0, heading: float = 0.0,
                   inclination: float = math.nan, triangle: VelocityTriangle | None = None,
                   steering_end_gamma: Sequence[float] = (), *, steering_law=None,
                   floor_is_error: bool = True, ground_is_error: bool = True) -> UpperStageResult:
    """Burn 1 -> coast to apogee -> burn 2 from an inertial in-plane ``state`` (section 3.2).

    ``m0`` is the mass at staging, ``m_burnout`` the dry + payload mass; time histories
    are offset by ``t_offset``. :func:`simulate_upper_stage` calls it after the Fig. 3.7
    conversion. Raises AnalysisError for states that cannot be flown.

    ``steering_law`` (instead of the steps): a linear-tangent law alpha(t, y) [rad]
    (:class:`~tsto_mdo.trajectory.upper_stage_guidance.LinearTangentSteering`), flown over
    the whole of burn 1 (guidance "optimal"). ``floor_is_error = False``: a coast
    below ``coast_floor_altitude`` is flown on (the result's ``coast_floor_margin`` is then
    negative) instead of raising; hitting the ground still raises unless ``ground_is_error =
    False`` (the steps): burn 1 is then flown on through the ground as a point mass, like the
    coast below the floor, and its lowest points (gamma crossing 0 upwards) count in the
    margin, so a stage that would crash is an orbit not reached with a negative margin.
    """
    r_t = R_EARTH + orbit_altitude
    fl = _Flight(thrust.thrust_vac, thrust.mass_flow, r_t, m_burnout, keep_history, t_offset, heading)
    if state.radius < R_EARTH:
        raise AnalysisError(f"upper stage: staging altitude {(state.radius - R_EARTH) / 1e3:.2f} km "
                            "is below the ground (must be >= 0)")
    y = np.array([state.radius, state.range_angle, state.velocity, state.flight_path_angle,
                  m0, 0.0, 0.0, 0.0])
    steps = _burn1_steps(steering_aoa, steering_duration, steering_end_gamma, steering_law)
    t_burn1, y, r_dip = _burn1(fl, y, steps, m0, orbit_altitude, ground_is_error)
    times, t, y = _coast(fl, t_burn1, y, coast_floor_altitude, floor_is_error, r_dip)
    t, y = _burn2(fl, t, y, orbit_altitude)
    times.update(burn1=t_burn1, burn2=t - t_burn1 - times["coast"])
    return _result(y, times, fl, state, thrust, m0, m_burnout, inclination, triangle, t_offset)


def _burn1_steps(steering_aoa, steering_duration, steering_end_gamma, steering_law) -> list:
    """Burn 1's (alpha or law, duration, end angle) segments: the steps then alpha = 0, or the law."""
    ends = tuple(steering_end_gamma) or (math.nan,) * len(steering_aoa)
    if not len(steering_aoa) == len(steering_duration) == len(ends):
        raise ValueError(f"steering: {len(steering_aoa)} angles, {len(steering_duration)} durations "
                         f"and {len(ends)} end angles; they must be equally long (end angles may be empty)")
    steps = [(a, d, g) for a, d, g in zip(steering_aoa, steering_duration, ends) if d > 0.0]
    if steering_law is not None:
        if steps:
            raise ValueError("steering: give either steps or a steering law, not both")
        return [(steering_law, math.inf, math.nan)]
    return steps + [(0.0, math.inf, math.nan)]


def _burn1(fl: _Flight, y, steps, m0: float, orbit_altitude: float, ground_is_error: bool = True):
    """Burn 1 until the osculating apogee reaches the target: (its end time, state, its lowest
    radius where gamma turns upwards: counted only when flown through the ground, else inf)."""
    t, r_t, r_dip = 0.0, fl.r_target, math.inf
    t_cap = (m0 - fl.m_floor) / fl.mass_flow  # powered time available incl. virtual propellant
    done = apsis_crossing(y[0], y[2], y[3], r_t) >= 0.0  # already on an orbit reaching the target
    for alpha, dur, gamma_end in steps:
        if done:
            break
        ends_on_gamma = not math.isnan(gamma_end)
        if ends_on_gamma and abs(y[3] - gamma_end) < GAMMA_END_TOL:
            continue  # already at the step's end angle: nothing to fly
        events = [_apogee_event(r_t)] + ([_gamma_event(gamma_end, y[3])] if ends_on_gamma else [])
        dip = len(events)  # gamma crossing 0 upwards: a lowest point (recorded only)
        events += [] if ground_is_error else [_event(usk.EV_STATE, 3, 0.0, 1, False)]
        seg = fl.integrate("burn 1", alpha, fl.thrust_vac, t, y, min(t + dur, t_cap),
                           events + fl.burn_events(ground_is_error))
        fl.check_burn(seg, "burn 1", ground_is_error)
        if not ground_is_error and seg.hit(dip):
            r_dip = min(r_dip, float(seg.y_events[dip][0]))
        t, y, done = seg.t, seg.y, seg.hit(0)
        if not done and t >= t_cap:
            raise AnalysisError("upper stage: time cap during burn 1: the apogee never reached "
                                f"{orbit_altitude / 1e3:.0f} km, even on virtual propellant")
    return t, y, r_dip


def _coast(fl: _Flight, t, y, coast_floor_altitude: float, floor_is_error: bool, r_dip: float = math.inf):
    """Coast to apogee: (the times and margins of the result, end time, end state)."""
    r_floor = R_EARTH + coast_floor_altitude
    # not floor_is_error: fly on below the floor, even through the ground (a point-mass
    # Kepler arc, like the virtual propellant): the margin, negative, is then smooth
    events = [_event(usk.EV_STATE, 3, 0.0, -1, True), _event(usk.EV_STATE, 0, r_floor, -1, floor_is_error)]
    if floor_is_error and y[0] < r_floor:
        raise AnalysisError(f"upper stage: burn 1 ends at {(y[0] - R_EARTH) / 1e3:.1f} km, below the "
                            f"{coast_floor_altitude / 1e3:.0f} km floor of the coast")
    # lowest radius of the coast, continuous in the inputs (the optimizer keeps it above the
    # floor): the cut-off point when climbing, the perigee when descending at cut-off
    r_min = y[0] if y[3] >= 0.0 else min(y[0], apsides_scalar(y[0], y[2], y[3])[1])
    r_min = min(r_min, r_dip)  # a burn 1 flown through the ground: its lowest point counts
    gamma_cutoff = float(y[3])  # >= 0: the coast climbs straight to apogee and cannot fail
    a_orbit = 1.0 / (2.0 / y[0] - y[2] ** 2 / MU_EQ314)
    period = 2.0 * math.pi * math.sqrt(max(a_orbit, y[0]) ** 3 / MU_EQ314)
    seg = fl.integrate("coast", 0.0, 0.0, t, y, t + 1.05 * period, events)
    if seg.hit(1) and floor_is_error:
        raise AnalysisError(f"upper stage falls back below {coast_floor_altitude / 1e3:.0f} km "
                            "during the coast to apogee")
    if not seg.hit(0):
        raise AnalysisError("upper stage: time cap: no apogee found within one orbit of coasting")
    times = {"coast": seg.t - t, "coast_speed_loss": y[2] - seg.y[2], "min_altitude": r_min - R_EARTH,
             "cutoff_flight_path_angle": gamma_cutoff, "coast_floor_margin": r_min - r_floor}
    return times, seg.t, seg.y


def _burn2(fl: _Flight, t, y, orbit_altitude: float):
    """Burn 2 at constant altitude (alpha holds gamma = 0) until the orbit has the energy of
    the circular target orbit: at r = r_t, gamma = 0 that is V = circular, i.e. perigee =
    apogee = target. (With alpha = 0 a long burn 2 sinks below r_t, after which the
    perigee, never above the current radius, cannot reach r_t.) Returns (end time, state)."""
    circular = _event(usk.EV_ENERGY, 0, -MU_EQ314 / (2.0 * fl.r_target), 1, True)
    if usk.event_value(np.array([circular], float), 0, np.asarray(y, float)) >= 0.0:
        return t, y
    t_cap2 = t + (y[4] - fl.m_floor) / fl.mass_flow
    seg = fl.integrate("burn 2", HOLD, fl.thrust_vac, t, y, t_cap2, [circular] + fl.burn_events())
    fl.check_burn(seg, "burn 2")
    if not seg.hit(0):
        raise AnalysisError("upper stage: time cap during burn 2: the orbit energy never reached "
                            f"that of the {orbit_altitude / 1e3:.0f} km circular orbit")
    return seg.t, seg.y


def _result(y, times, fl, state0, thrust, m0, m_burnout, inclination, tri, t_offset) -> UpperStageResult:
    r, _, v, gam, m_end, l_grav, l_steer, l_ideal = y
    remaining = float(m_end - m_burnout)
    ins_a, ins_p = apsides_scalar(r, v, gam)
    if remaining >= 0.0 or fl.burnout is None:
        ach_a, ach_p = ins_a, ins_p
    else:  # orbit achieved with the real propellant: at burnout
        yb = fl.burnout
        ach_a, ach_p = apsides_scalar(yb[0], yb[2], yb[3])
    flight = v - state0.velocity
    budget = DeltaVBudget(flight_velocity=float(flight), gravity_loss=float(l_grav), aerodynamic_loss=0.0,
                          pressure_loss=0.0, steering_loss=float(l_steer), total=float(l_ideal))
    return UpperStageResult(
        reached=bool(remaining >= 0.0 and abs(ach_a - fl.r_target) <= ORBIT_TOLERANCE
                     and abs(ach_p - fl.r_target) <= ORBIT_TOLERANCE), apogee_altitude=ach_a - R_EARTH, perigee_altitude=ach_p - R_EARTH,
        inclination=inclination, propellant_remaining=remaining,
        propellant_mass_fraction=(m0 - m_burnout) / m0, budget=budget,
        ideal_delta_v_rocket=float(tsiolkovsky_delta_v(thrust.isp_vac, m0, m_end)),
        gravity_loss_coast=times["coast_speed_loss"],
        insertion_apogee_altitude=ins_a - R_EARTH, insertion_perigee_altitude=ins_p - R_EARTH,
        burn1_duration=times["burn1"], coast_duration=times["coast"], burn2_duration=times["burn2"],
        initial_state=state0, triangle=tri,
        yaw_loss_estimate=yaw_loss_estimate(state0.cross_track_velocity, l_ideal),
        staging_time=t_offset, rhs_evaluations=fl.nfev, min_altitude=times["min_altitude"],
        cutoff_flight_path_angle=times["cutoff_flight_path_angle"],
        coast_floor_margin=times["coast_floor_margin"], history=fl.history)
