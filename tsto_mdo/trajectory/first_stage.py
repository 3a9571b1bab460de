"""First-stage trajectory: brake release to stop on the runway (thesis section 3.1).

Planar motion over a flat, non-rotating Earth (Eq. 3.1-3.5) with gravity Eq. 3.14 and
the standard atmosphere; an optional curvature term (V/r) cos(gamma) in Eq. 3.2. The
flight is a chain of segments, each with its own guidance law (angle of attack, bank,
thrust on/off) and a located end event. Each segment is flown in compiled code
(:mod:`tsto_mdo.trajectory.flight_kernel`: the right-hand side, the guidance laws, a
Dormand-Prince 5(4) integrator with SciPy RK45's step control and its event location); this
module chains the segments and keeps their histories:

1. ``takeoff_run``: ground run at alpha 0 with rolling friction to V_LOF (Eq. 3.6 at
   alpha_max,LG); ``takeoff_climb``: alpha_max,LG to the screen height.
2. ``ascent``: alpha of max L/D until gamma reaches the staging angle (floored by the
   gamma-hold alpha: at low speed the max-L/D lift is below the weight and the vehicle
   would sink back to the runway); ``ascent_hold``:
   alpha from rhs(Eq. 3.2) = 0 (gamma held) until burn-out minus the boostback reserve.
   Staging drops the upper-stage mass.
3. ``coast``: ballistic (thrust off, alpha 0) until the descent crosses the entry altitude.
4. ``reentry_1`` alpha_max; ``reentry_2`` heat flux (Eq. 3.7) held at the reference by
   modulating alpha (drag modulation, see ``flight_kernel.alpha_heat_track``);
   ``reentry_3`` alpha of max L/D until the pull-out Mach.
5. ``turn``: unpowered, alpha 25 deg, bank 45 deg (Eq. 3.9-3.11), heading a state.

   A dive that reaches the runway altitude (e.g. a load-limited pull-out) is not an
   AnalysisError: from re-entry to the end of the turn the flight goes on below the runway
   through a virtual terrain (the standard atmosphere to -5 km, held below), so that the
   dive's lowest altitude and ``reentry_floor_margin_km`` fall smoothly below zero; the
   glide and landing then report a landing where the return ended (far from the runway).
6. ``boostback`` (option, section 5.4) then ``glideback`` at alpha of max L/D(M) to the
   screen height.
7. ``flare`` at constant alpha to gamma = 0 (or ground contact), ``landing_run`` braking
   Eq. 3.12-3.13 to standstill.

Options: reverse take-off (section 5.3: ``ascent_reverse``, ``ascent_reverse_hold`` at a
shallow gamma in the negative downrange direction, then ``pitch_over`` over the top to
the staging angle in the positive direction) and air launch (section 3.3: start in the
air, no take-off, no turn, lands downrange).

Conventions: gamma is measured from the +downrange direction in the vertical plane, so
flying towards -downrange upright is gamma near 180 deg with bank 180 deg (lift
rotates the velocity towards decreasing gamma); the half loop of the reverse take-off
is a continuous pull in that attitude. Heading psi (0 = outbound, 180 deg = back to the
runway) only changes in the turn. Downrange rate = V cos(gamma) cos(psi).

Delta-V budget (Eq. 3.15-3.19) from brake release to staging, integrated as ODE
states; rolling friction on the runway is not one of the thesis's four losses and is
reported as ``other_loss``. Load factor = body-normal aerodynamic force / (m g0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from openmdao.api import AnalysisError

from . import flight_kernel as kern
from ..aero.table import AeroTable
from ..case import Trajectory
from ..environment.atmosphere import TABLE as ATMOSPHERE_TABLE, atmosphere_scalar
from ..environment.gravity import gravity_scalar
from ..physics.heating import heat_flux_coefficient
from .flight_kernel import IG, IH, IM, IPSI, IV, IX, N_STATE, ILA, ILF, ILG, ILP, ILS  # noqa: F401
from .history import History
from .losses import DeltaVBudget, tsiolkovsky_delta_v
from .states import StageThrust, StagingState

FT = 0.3048
DEG = math.pi / 180.0
V_STALL_MIN = 10.0  # flight below this speed [m/s] is a stall (no usable lift)
# Virtual terrain of the return (see _Flight.segment): below the atmosphere table's floor the
# air is held at its -5 km state (flight_kernel.H_VIRTUAL_FLOOR); a dive deeper than this
# below the runway is no pull-out at all and stays an AnalysisError
VIRTUAL_DEPTH_MAX = 50.0e3

# absolute tolerances of the state at rtol = _RTOL_REF; they scale with the case's rtol (at a
# fixed atol a tighter rtol stops paying below ~1e-8: the position, speed, angle and mass
# errors are then held by atol; see case.Trajectory.rtol for the choice)
_ATOL = np.array([1e-2, 1e-3, 1e-5, 1e-8, 1e-4, 1e-8, 1e-2, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5])
_RTOL_REF = 1e-7
_MODES = {"fixed": kern.MODE_FIXED, "ground": kern.MODE_FIXED, "max_ld": kern.MODE_MAX_LD,
          "climb": kern.MODE_CLIMB, "hold": kern.MODE_HOLD, "heat_track": kern.MODE_HEAT_TRACK}
_AUX = ("alpha", "mach", "dynamic_pressure", "load_factor", "heat_flux", "thrust")  # kernel order


@dataclass(frozen=True)
class FirstStageInputs:
    """Everything the first-stage simulation needs (SI units), no OpenMDAO required."""
    dry_mass: float  # first-stage dry mass [kg]
    propellant_mass: float  # first-stage propellant incl. any boostback reserve [kg]
    upper_stage_mass: float  # upper-stage total mass dropped at staging [kg]
    thrust: StageThrust
    aero: AeroTable
    nose_radius: float  # stagnation-point radius = wing LE radius [m] (Eq. 3.8)
    s_ref: float | None = None  # reference area [m^2]; None = aero.s_ref
    launch_elevation: float = 0.0  # runway altitude [m]
    settings: Trajectory = field(default_factory=Trajectory)
    # model uncertainty of the air density (case key uncertainty.atmospheric_density): the
    # standard atmosphere's density x this wherever the flight reads it (flight_kernel.env)
    density_factor: float = 1.0

    def __post_init__(self):
        for name, lo in (("dry_mass", 0.0), ("propellant_mass", 0.0), ("nose_radius", 0.0),
                         ("density_factor", 0.0)):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > lo):
                raise ValueError(f"FirstStageInputs.{name} = {v}: must be finite and > {lo}")
        if not (math.isfinite(self.upper_stage_mass) and self.upper_stage_mass >= 0.0):
            raise ValueError(f"FirstStageInputs.upper_stage_mass = {self.upper_stage_mass}: "
                             "must be finite and >= 0")
        if not (self.thrust.thrust_vac > 0 and self.thrust.mass_flow > 0):
            raise ValueError("FirstStageInputs.thrust: thrust_vac and mass_flow must be > 0")
        if self.s_ref is not None and not self.s_ref > 0:
            raise ValueError(f"FirstStageInputs.s_ref = {self.s_ref}: must be > 0")

    @property
    def takeoff_mass(self) -> float:
        return self.dry_mass + self.propellant_mass + self.upper_stage_mass


@dataclass
class FirstStageResult:
    """Outputs of one first-stage flight."""
    staging: StagingState
    delta_v: DeltaVBudget  # brake release (or air-launch release) to staging
    ret: dict  # summary ``return`` object (docs/summary_json.md)
    history: History
    n_rhs: int  # right-hand-side evaluations
    segment_end_times: dict  # label -> end time [s]
    staging_mass: float  # mass just before separation [kg]

    def return_summary(self) -> dict:
        return dict(self.ret)


def _context(inp: FirstStageInputs, s_ref: float):
    """The kernel's flight context (flight_kernel.C_*): constants, the segment's guidance
    (set per segment), the aero table as arrays, the atmosphere table, the error/count slots."""
    s, table = inp.settings, inp.aero
    par = np.zeros(kern.N_CONTEXT)
    par[kern.P_S], par[kern.P_FVAC] = s_ref, inp.thrust.thrust_vac
    par[kern.P_KAE] = inp.thrust.quality_factor * inp.thrust.exit_area
    par[kern.P_MDOT] = inp.thrust.mass_flow
    par[kern.P_KHEAT] = heat_flux_coefficient(inp.nose_radius, s.reentry.wall_temperature_ratio)
    par[kern.P_N1], par[kern.P_N2] = s.reentry.heat_flux_n1, s.reentry.heat_flux_n2
    par[kern.P_CURV] = float(s.include_curvature)
    par[kern.P_PULLUP] = s.ascent.pullup_extra_aoa_deg * DEG
    par[kern.P_HEAT_GAIN] = s.reentry.heat_flux_gain_per_s
    par[kern.P_AMAX_REENTRY] = s.reentry.max_aoa_deg * DEG
    par[kern.P_RHO_FACTOR] = inp.density_factor
    alpha = np.asarray(table.alpha_deg * DEG, dtype=float)
    a_ld, _ld = table.max_lift_to_drag()
    relief = table.extra.get("cd_plume_relief", np.zeros(table.mach.size))
    per_mach = np.vstack([np.asarray(table.mach, float), np.asarray(relief, float),
                          np.asarray(a_ld, float) * DEG])
    per_alpha = np.vstack([alpha, [math.sin(a) for a in alpha.tolist()]])
    coef = np.stack([np.asarray(table.cl, float), np.asarray(table.cd, float)])
    return tuple(np.ascontiguousarray(a, dtype=float)
                 for a in (par, per_mach, per_alpha, coef, ATMOSPHERE_TABLE))


class _Flight:
    """Guidance context, histories and the segment runner of one flight; the equations of
    motion and the guidance laws are :mod:`flight_kernel`'s."""

    def __init__(self, inp: FirstStageInputs, integrator: str = "compiled"):
        if integrator not in ("compiled", "scipy"):
            raise ValueError(f"integrator {integrator!r}: 'compiled' or 'scipy'")
        self.inp, self.s = inp, inp.settings
        self.S = inp.s_ref if inp.s_ref is not None else inp.aero.s_ref
        self.ctx = _context(inp, self.S)
        self.seg = self.info = self.ctx[kern.C_PAR]  # guidance and error slots (kern.G_*, I_*)
        self.h_ground = inp.launch_elevation
        self.integrator = integrator
        self.label = None
        self.virtual_return = False  # the return's dive is (see _reentry)
        self.watched = {}  # label -> (t, y) of its first non-terminal "watch" event
        self.history = History()
        self.end_times = {}

    @property
    def n_rhs(self) -> int:
        """Right-hand-side evaluations so far (the recording is not counted)."""
        return int(self.info[kern.I_NRHS])

    def set_friction(self, mu: float):
        """Runway friction coefficient of the ground segments that follow."""
        self.seg[kern.G_FRICTION] = mu

    def set_heat_track(self, q_track: float):
        """Heat flux [W/m^2] the heat-tracking law holds."""
        self.seg[kern.G_QTRACK] = q_track

    def coefficients(self, mach: float, alpha: float):
        """(CL, CD) of the table at a Mach and alpha [rad]."""
        return kern.aero_coefficients(self.ctx, mach, alpha)

    def probe(self, event, t, y) -> float:
        """Value of an event function (kind, index, value) at (t, y) under the guidance of
        the last segment flown, as the segments' events see it."""
        kind, index, value = event
        v = kern.event_value(self.ctx, kind, index, float(value), float(t), np.asarray(y, float))
        self._check_altitude()
        return float(v)

    def _check_altitude(self):
        if self.info[kern.I_ERR] != 0.0:
            h = self.info[kern.I_ERR_H]
            self.info[kern.I_ERR] = 0.0
            raise AnalysisError(f"first-stage trajectory, segment '{self.label}': altitude "
                                f"{h / 1e3:.1f} km left the atmosphere model range")

    def atm(self, h):
        """(T, p, rho, a, mu) at a runway altitude h, the density times the case's density
        factor (the flight reads the air in flight_kernel.env the same way)."""
        T, p, rho, a, mu = atmosphere_scalar(h)
        return T, p, rho * self.inp.density_factor, a, mu

    def _guide(self, mode, thrust, bank, ground, alpha, n_cap, virtual):
        """The guidance of the next segment (flight_kernel.G_*)."""
        seg = self.seg
        seg[kern.G_MODE], seg[kern.G_THRUST], seg[kern.G_BANK] = _MODES[mode], thrust, bank
        seg[kern.G_GROUND], seg[kern.G_ALPHA] = ground, alpha
        seg[kern.G_NCAP], seg[kern.G_VIRTUAL] = n_cap, virtual

    def _failure_events(self, fail_events, ground, virtual):
        """Ground impact (or the abyss below the virtual terrain) and stall, which raise."""
        if not fail_events or ground:
            return []
        floor = (("__abyss", _ev(IH, self.h_ground - VIRTUAL_DEPTH_MAX), -1) if virtual
                 else ("__ground", _ev(IH, self.h_ground), -1))
        return [floor, ("__stall", _ev(IV, V_STALL_MIN), -1)]

    def segment(self, label, t0, y0, t_cap, events, *, mode, thrust=False, bank=0.0,
                ground=False, alpha=0.0, fail_events=True, n_cap=0.0, virtual=False, watch=None):
        """Integrate one segment to its first terminal event; returns (name, t, y).

        ``events``: (name, (kind, index, value), direction) triples (:func:`_ev` and the
        flight_kernel.EV_* kinds). Added unless ``fail_events`` is False: ground impact and
        stall, which raise. ``virtual`` (the return from re-entry to the glide): the runway
        does not stop the flight; it goes on below it through a virtual terrain (the air
        below the atmosphere table's floor held), so that the dive's lowest altitude, hence
        ``reentry_floor_margin_km``, keeps falling smoothly below zero instead of ending in
        an AnalysisError; a dive more than ``VIRTUAL_DEPTH_MAX`` below the runway still
        raises. ``watch``: one (name, event, direction) located without ending the segment
        (its first (t, y) is kept in ``self.watched[label]``); neither changes the
        integration of a flight that never goes below the runway.
        """
        self.label = label
        self._guide(mode, thrust, bank, ground, alpha, n_cap, virtual)
        evs = list(events) + self._failure_events(fail_events, ground, virtual)
        status, ts, ys, aux, hit = self._fly(t0, y0, t0 + t_cap, _event_arrays(evs, watch))
        self._check_status(label, status, t_cap)
        name, te, ye = evs[int(hit[0])][0], float(ts[-1]), np.array(ys[-1])
        self.record(label, ts, ys, aux)
        self.end_times[label] = te
        if watch is not None:
            self.watched[label] = (float(hit[3]), np.array(hit[4:])) if hit[2] >= 0 else None
        _raise_failure_event(label, name, te, ye, y0)
        return name, te, ye

    def _fly(self, t0, y0, t_bound, ev):
        rtol = float(self.s.rtol)
        args = (self.ctx, float(t0), np.array(y0, float), float(t_bound), rtol,
                _ATOL * (rtol / _RTOL_REF), ev)
        try:
            if self.integrator == "scipy":
                from .flight_reference import fly_segment_scipy
                return fly_segment_scipy(*args)
            return kern.call_compiled(kern.fly_segment, *args)
        except (ValueError, ZeroDivisionError, OverflowError) as exc:
            raise AnalysisError(f"first-stage trajectory, segment '{self.label}': integration "
                                f"failed ({exc})") from None

    def _check_status(self, label, status, t_cap):
        """AnalysisError for a segment that did not end on one of its events."""
        if status == kern.ST_EVENT:
            return
        self._check_altitude()
        if status == kern.ST_CAP:
            raise AnalysisError(f"first-stage trajectory, segment '{label}': did not end "
                                f"within its time cap of {t_cap:.0f} s")
        why = {kern.ST_STEP_TOO_SMALL: "Required step size is less than spacing between numbers.",
               kern.ST_ROOT_SIGN: "event location: no sign change on the step's interpolant",
               kern.ST_ROOT_CONV: "event location did not converge"}.get(status, str(status))
        raise AnalysisError(f"first-stage trajectory, segment '{label}': integrator "
                            f"failed ({why})")

    def record(self, label, t_arr, y_arr, aux):
        """Append a segment's samples (rows of y_arr) and recorded quantities to the history."""
        self.history.append(label, time=t_arr, altitude=y_arr[:, IH], velocity=y_arr[:, IV],
                            gamma=y_arr[:, IG], downrange=y_arr[:, IX], mass=y_arr[:, IM],
                            heading=y_arr[:, IPSI], **dict(zip(_AUX, aux.T)))


def _raise_failure_event(label, name, te, ye, y0):
    """The AnalysisError of a segment ended by a failure event (see _Flight.segment)."""
    if name == "__abyss":
        raise AnalysisError(f"first-stage trajectory, segment '{label}': the return dives "
                            f"more than {VIRTUAL_DEPTH_MAX / 1e3:.0f} km below the runway "
                            f"(t = {te:.1f} s, V = {ye[IV]:.0f} m/s): no pull-out")
    if name == "__ground":
        raise AnalysisError(f"first-stage trajectory, segment '{label}': the vehicle hits "
                            f"the ground at t = {te:.1f} s (V = {ye[IV]:.0f} m/s)")
    if name == "__stall":
        raise AnalysisError(f"first-stage trajectory, segment '{label}': the vehicle stalls "
                            f"(speed below {V_STALL_MIN:.0f} m/s) at t = {te:.1f} s, "
                            f"altitude {ye[IH] / 1e3:.2f} km; the segment began at "
                            f"V = {y0[IV]:.0f} m/s, flight-path angle "
                            f"{math.degrees(y0[IG]):.0f} deg")


def _ev(index, value):
    """Event: state ``index`` crosses ``value``."""
    return (kern.EV_STATE, index, value)


def _event_arrays(evs, watch):
    """The kernel's event arrays (kind, index, value, direction, terminal) of a segment's
    terminal events and its optional watch event."""
    rows = [(spec, d, 1.0) for _name, spec, d in evs]
    if watch is not None:
        rows.append((watch[1], watch[2], 0.0))
    return (np.array([r[0][0] for r in rows], np.int64), np.array([r[0][1] for r in rows], np.int64),
            np.array([float(r[0][2]) for r in rows]), np.array([float(r[1]) for r in rows]),
            np.array([r[2] for r in rows]))


def simulate_first_stage(inp: FirstStageInputs, integrator: str = "compiled") -> FirstStageResult:
    """Fly the first stage from brake release (or air-launch release) to standstill.

    One function per phase below (take-off or release, ascent, coast, re-entry, turn,
    glideback, landing), each flying its segments on the shared :class:`_Flight`.
    Raises ``openmdao.api.AnalysisError`` naming the segment when the flight cannot be
    completed (never reaches the staging angle, stalls, hits the ground, never
    re-enters, exceeds a segment's time cap).

    ``integrator``: "compiled" (flight_kernel) or "scipy", SciPy's ``solve_ivp`` RK45 driving
    the same compiled right-hand side and events: the reference the tests compare with.
    """
    s = inp.settings
    f = _Flight(inp, integrator)
    h0 = inp.launch_elevation
    if s.air_launch.enabled and s.reverse_takeoff.enabled:
        raise ValueError("trajectory: air_launch and reverse_takeoff cannot both be enabled")
    reserve = s.boostback.reserve_fraction * inp.propellant_mass
    m_burnout = inp.takeoff_mass - (inp.propellant_mass - reserve)

    t, y, v0, takeoff_run = (_air_launch_state(inp) if s.air_launch.enabled
                             else _takeoff(f, inp, m_burnout))
    t, y, bank = _ascent(f, s, t, y, m_burnout)
    # ---- staging
    staging_mass = float(y[IM])
    staging = StagingState(time=t, altitude=float(y[IH]), velocity=float(y[IV]),
                           flight_path_angle=float(y[IG]), downrange=float(y[IX]))
    total = float(tsiolkovsky_delta_v(inp.thrust.isp_vac, inp.takeoff_mass, staging_mass))
    budget = DeltaVBudget(flight_velocity=float(y[IV] - v0), gravity_loss=float(y[ILG]),
                          aerodynamic_loss=float(y[ILA]), pressure_loss=float(y[ILP]),
                          steering_loss=float(y[ILS]), total=total, other_loss=float(y[ILF]))
    y = y.copy()
    y[IM] -= inp.upper_stage_mass
    t, y = _coast(f, s, t, y, staging.time)
    reentry_downrange = float(y[IX])
    t, y = _reentry(f, s, t, y)
    altitude_after = float(y[IH])
    screen_gl = h0 + s.glideback.screen_height_ft * FT
    dive_bottom = None
    if not s.air_launch.enabled:
        t, y, dive_bottom = _turn(f, s, t, y, screen_gl)
    glide_start = float(y[IX])
    t, y = _glideback(f, s, t, y, reserve, screen_gl)
    landing_downrange = float(y[IX])
    t, y, landing_run = _landing(f, s, t, y, h0)

    ret = _return_summary(f.history, s, staging.time, h0, reentry_downrange, altitude_after,
                          glide_start, landing_downrange, landing_run, takeoff_run,
                          dive_bottom)
    return FirstStageResult(staging=staging, delta_v=budget, ret=ret, history=f.history,
                            n_rhs=f.n_rhs, segment_end_times=dict(f.end_times),
                            staging_mass=staging_mass)


def _air_launch_state(inp: FirstStageInputs):
    """Segment 1 of the validation case (3.3): the release state from the carrier aircraft."""
    air = inp.settings.air_launch
    y = np.zeros(N_STATE)
    y[IM] = inp.takeoff_mass
    y[IH] = air.altitude_km * 1e3
    y[IV] = air.velocity_m_s
    y[IG] = air.flight_path_angle_deg * DEG
    return 0.0, y, air.velocity_m_s, 0.0


def _takeoff(f: _Flight, inp: FirstStageInputs, m_burnout: float):
    """Segment 1 (3.1.1): ground run to the lift-off speed of Eq. 3.6, climb to the screen
    height at alpha_max,LG; returns (t, y, initial speed 0, take-off ground run)."""
    s = inp.settings
    caps, rto = s.time_caps, s.reverse_takeoff
    h0 = inp.launch_elevation
    a_lg = s.takeoff.max_aoa_landing_gear_deg * DEG
    m_to = inp.takeoff_mass
    y = np.zeros(N_STATE)
    y[IM] = m_to
    y[IH] = h0
    y[IG] = math.pi if rto.enabled else 0.0
    # Eq. 3.6: lift-off speed at alpha_max,LG (two passes for the Mach dependence)
    _, _, rho0, a0, _ = f.atm(h0)
    g0h = gravity_scalar(h0)
    v_lof = 50.0
    for _ in range(3):
        cl_lof, _cd = f.coefficients(v_lof / a0, a_lg)
        if cl_lof <= 0.0:
            raise AnalysisError("first-stage trajectory, segment 'takeoff_run': lift "
                                f"coefficient {cl_lof:.3f} at alpha_max,LG is not positive")
        v_lof = math.sqrt(2.0 * m_to * g0h / (cl_lof * rho0 * f.S))
    f.set_friction(s.takeoff.rolling_friction)
    bank = math.pi if rto.enabled else 0.0
    name, t, y = f.segment("takeoff_run", 0.0, y, caps.takeoff_s,
                           [("lof", _ev(IV, v_lof), 1), ("burnout", _ev(IM, m_burnout), -1)],
                           mode="ground", thrust=True, ground=True, alpha=0.0, bank=bank)
    if name == "burnout":
        raise AnalysisError("first-stage trajectory, segment 'takeoff_run': burn-out before "
                            f"the lift-off speed of {v_lof:.0f} m/s")
    takeoff_run = abs(y[IX])
    screen_to = h0 + s.takeoff.screen_height_ft * FT
    name, t, y = f.segment("takeoff_climb", t, y, caps.takeoff_s - t,
                           [("screen", _ev(IH, screen_to), 1),
                            ("burnout", _ev(IM, m_burnout), -1)],
                           mode="fixed", thrust=True, alpha=a_lg, bank=bank)
    if name == "burnout":
        raise AnalysisError("first-stage trajectory, segment 'takeoff_climb': burn-out "
                            "before the screen height")
    return t, y, 0.0, takeoff_run


def _ascent(f: _Flight, s, t, y, m_burnout: float):
    """Segment 2 (3.1.2, 5.3): pull-up to the staging flight-path angle, then gamma held to
    burn-out; the reverse take-off climbs backwards and pitches over the top. Returns
    (t, y, bank of the flight: pi after a reverse take-off)."""
    t_ascent0 = t
    burn = ("burnout", _ev(IM, m_burnout), -1)

    def cap_left(t_now):
        return s.time_caps.ascent_s - (t_now - t_ascent0)

    if s.reverse_takeoff.enabled:
        t, y = _ascent_reverse(f, s, t, y, burn, cap_left)
        bank = math.pi
    else:
        t, y = _ascent_forward(f, s, t, y, burn, cap_left)
        bank = 0.0
    name, t, y = f.segment("ascent_hold", t, y, cap_left(t), [burn], mode="hold",
                           thrust=True, bank=bank)
    return t, y, bank


def _ascent_reverse(f: _Flight, s, t, y, burn, cap_left):
    """Section 5.3: climb towards -downrange to the initial reverse flight-path angle, hold
    it to the pitch-over altitude, pitch over the top to the staging angle."""
    rto = s.reverse_takeoff
    g_rev = math.pi - rto.initial_flight_path_angle_deg * DEG
    name, t, y = f.segment("ascent_reverse", t, y, cap_left(t),
                           [("gamma", _ev(IG, g_rev), -1), burn],
                           mode="climb", thrust=True, bank=math.pi)
    if name == "burnout":
        raise AnalysisError("first-stage trajectory, segment 'ascent_reverse': burn-out "
                            "before the initial reverse flight-path angle is reached")
    h_po = rto.pitch_over_altitude_km * 1e3
    if y[IH] < h_po:
        name, t, y = f.segment("ascent_reverse_hold", t, y, cap_left(t),
                               [("alt", _ev(IH, h_po), 1), burn],
                               mode="hold", thrust=True, bank=math.pi)
        if name == "burnout":
            raise AnalysisError("first-stage trajectory, segment 'ascent_reverse_hold': "
                                "burn-out before the pitch-over altitude")
    name, t, y = f.segment("pitch_over", t, y, cap_left(t),
                           [("gamma", _ev(IG, s.staging_flight_path_angle_deg * DEG), -1), burn],
                           mode="fixed", thrust=True, bank=math.pi,
                           alpha=rto.pitch_over_aoa_deg * DEG)
    if name == "burnout":
        raise AnalysisError("first-stage trajectory, segment 'pitch_over': burn-out before "
                            "the staging flight-path angle is reached")
    return t, y


def _ascent_forward(f: _Flight, s, t, y, burn, cap_left):
    """The pull-up delay (gamma held), then the climb law to the staging angle."""
    delay = s.ascent.pullup_delay_s
    if delay > 0.0:
        # hold the take-off flight-path angle until the climb law leaves its gamma-hold
        # floor (what the law flies anyway), then for the delay, then pull up: the delay
        # acts from 0 s (measured from the screen height it changed nothing for ~12 s)
        off_floor = (kern.EV_OFF_FLOOR, 0, 0.0)
        if f.probe(off_floor, t, y) < 0.0:
            name, t, y = f.segment("ascent_accelerate", t, y, cap_left(t),
                                   [("off_floor", off_floor, 1), burn], mode="hold", thrust=True)
            if name == "burnout":
                raise AnalysisError("first-stage trajectory, segment 'ascent_accelerate': "
                                    "burn-out before the pull-up")
        name, t, y = f.segment("ascent_accelerate", t, y, cap_left(t),
                               [("delay", (kern.EV_TIME, 0, t + delay), 1), burn],
                               mode="hold", thrust=True)
        if name == "burnout":
            raise AnalysisError("first-stage trajectory, segment 'ascent_accelerate': burn-out "
                                f"within the pull-up delay of {delay:.1f} s")
    gamma_s = s.staging_flight_path_angle_deg * DEG
    if y[IG] < gamma_s:
        name, t, y = f.segment("ascent", t, y, cap_left(t),
                               [("gamma", _ev(IG, gamma_s), 1), burn],
                               mode="climb", thrust=True)
        if name == "burnout":
            raise AnalysisError(
                "first-stage trajectory, segment 'ascent': burn-out before the staging "
                f"flight-path angle of {s.staging_flight_path_angle_deg:.1f} deg is reached "
                f"(gamma = {y[IG] / DEG:.1f} deg)")
    return t, y


def _coast(f: _Flight, s, t, y, staging_time: float):
    """Segment 3 (3.1.3): ballistic coast from staging to the entry altitude."""
    caps = s.time_caps
    h_entry = s.reentry.entry_altitude_km * 1e3
    name, t, y = f.segment("coast", t, y, caps.coast_s,
                           [("entry", _ev(IH, h_entry), -1), ("apogee", _ev(IG, 0.0), -1)],
                           mode="fixed", alpha=0.0)
    if name == "apogee" and y[IH] > h_entry:  # apogee above the entry altitude: coast down to it
        name, t, y = f.segment("coast", t, y, caps.coast_s - (t - staging_time),
                               [("entry", _ev(IH, h_entry), -1)], mode="fixed", alpha=0.0)
    # else: the arc never leaves the atmosphere; re-entry starts at apogee
    return t, y


def _reentry(f: _Flight, s, t, y):
    """Segment 4 (3.1.4, Fig. 3.4): alpha_max to the heat-flux peak (or the reference flux),
    heat-flux tracking, then alpha of max L/D to the pull-out Mach; each phase under the
    case's load-factor limit when it has one."""
    caps, ree = s.time_caps, s.reentry
    t_re0 = t
    a_max = ree.max_aoa_deg * DEG
    mach_spec = (kern.EV_MACH, 0, ree.pullout_mach)  # Mach - pull-out Mach
    mach_po = ("pullout", mach_spec, -1)
    dlnq = (kern.EV_DLNQ, 0, 0.0)  # d ln(q_heat)/dt; zero at the heat-flux peak

    q_ref = ree.reference_heat_flux_kW_m2 * 1e3
    n_cap = ree.max_load_factor
    # the dive from above the pull-out Mach is flown on through the virtual terrain (its lowest
    # altitude is the smooth floor margin); an arc that never gets that fast cannot pull out
    # and still ends on the ground (an AnalysisError)
    virtual = f.probe(mach_spec, t, y) > 0.0
    f.virtual_return = virtual
    name, t, y = f.segment("reentry_1", t, y, ree_cap(caps, t, t_re0),
                           [("peak", dlnq, -1), mach_po], mode="fixed", alpha=a_max, n_cap=n_cap,
                           virtual=virtual)
    if name == "peak":
        q_peak = f.probe((kern.EV_HEAT, 0, 0.0), t, y)
        if q_peak > q_ref:
            name, t, y = f.segment("reentry_1", t, y, ree_cap(caps, t, t_re0),
                                   [("qref", (kern.EV_HEAT, 0, q_ref), -1), mach_po],
                                   mode="fixed", alpha=a_max, n_cap=n_cap, virtual=virtual)
            f.set_heat_track(q_ref)
        else:  # peak below the reference: hold the peak value (thesis 3.1.4)
            f.set_heat_track(q_peak)
    if name != "pullout":
        # the drag the heat flux asks for falls to that of alpha of max L/D
        track_end = (kern.EV_TRACK_END, 0, 0.0)
        if f.probe(track_end, t, y) > 0.0:
            name, t, y = f.segment("reentry_2", t, y, ree_cap(caps, t, t_re0),
                                   [("alpha_ld", track_end, -1), mach_po], mode="heat_track", n_cap=n_cap,
                                   virtual=virtual)
    if name != "pullout" and f.probe(mach_spec, t, y) > 0.0:
        name, t, y = f.segment("reentry_3", t, y, ree_cap(caps, t, t_re0), [mach_po],
                               mode="max_ld", n_cap=n_cap, virtual=virtual)
    return t, y


def _turn(f: _Flight, s, t, y, screen_gl: float):
    """Segment 5 (3.1.5, Eq. 3.9-3.11): banked unpowered turn back towards the runway.

    Returns (t, y, dive bottom): the turn is flown to its heading whatever its altitude
    (virtual terrain below the runway, see :meth:`_Flight.segment`; a turn that ends below
    the screen height has no glide). When the re-entry hands over still descending (the
    pull-out Mach comes before the bottom of the dive), the dive goes on into the turn: its
    bottom is the first gamma = 0 of the turn (dh/dt = V sin gamma, Eq. 3.3), located as an
    event, or the turn's end if it never levels; None when the turn starts climbing. After a
    re-entry that never got above the pull-out Mach (no virtual terrain, see _reentry) the
    turn must end above the screen height, or it is an AnalysisError."""
    descending = y[IG] < 0.0
    virtual = f.virtual_return
    events = [("heading", _ev(IPSI, s.turn.heading_change_deg * DEG), 1)]
    if not virtual:
        events.append(("screen", _ev(IH, screen_gl), -1))
    name, t, y = f.segment("turn", t, y, s.time_caps.turn_s, events,
                           mode="fixed", alpha=s.turn.aoa_deg * DEG,
                           bank=s.turn.bank_deg * DEG, n_cap=s.reentry.max_load_factor,
                           virtual=virtual, watch=("bottom", _ev(IG, 0.0), 1))
    if name == "screen":
        raise AnalysisError("first-stage trajectory, segment 'turn': reaches the screen "
                            "height before completing the turn")
    bottom = None
    if descending:
        level = f.watched["turn"]
        bottom = float(level[1][IH]) if level is not None else float(y[IH])
    return t, y, bottom


def _glideback(f: _Flight, s, t, y, reserve: float, screen_gl: float):
    """Segment 6 (3.1.6, 5.4): the boostback reserve burnt at alpha of max L/D, then the glide
    at alpha of max L/D down to the screen height."""
    caps, n_cap = s.time_caps, s.reentry.max_load_factor
    t_gl0 = t
    name = ""
    if y[IH] <= screen_gl:
        # the turn (or an air-launched re-entry) ends below the screen height: no glide, the
        # landing follows at once (a result, far from the runway: see _return_summary)
        return t, y
    if reserve > 0.0:
        name, t, y = f.segment("boostback", t, y, caps.glideback_s,
                               [("empty", _ev(IM, y[IM] - reserve), -1),
                                ("screen", _ev(IH, screen_gl), -1)],
                               mode="max_ld", thrust=True, n_cap=n_cap)
    if name != "screen":
        name, t, y = f.segment("glideback", t, y, caps.glideback_s - (t - t_gl0),
                               [("screen", _ev(IH, screen_gl), -1)], mode="max_ld", n_cap=n_cap)
    return t, y


def _landing(f: _Flight, s, t, y, h0: float):
    """Segment 7 (3.1.7, Eq. 3.12-3.13): flare to gamma = 0 or ground contact, braking run;
    returns (t, y, landing ground run)."""
    caps = s.time_caps
    if y[IH] > h0:
        name, t, y = f.segment("flare", t, y, caps.landing_s,
                               [("level", _ev(IG, 0.0), 1), ("touch", _ev(IH, h0), -1)],
                               mode="fixed", alpha=s.landing.flare_aoa_deg * DEG,
                               fail_events=False)
    # else the return ended in the virtual terrain below the runway: it "lands" there, with
    # the braking run of its speed (consistent values of a design that does not return)
    y = y.copy()
    x_td = y[IX]
    y[IH], y[IG] = h0, 0.0
    f.set_friction(s.landing.braking_fraction * s.landing.max_friction)
    name, t, y = f.segment("landing_run", t, y, caps.landing_s,
                           [("stop", _ev(IV, 0.0), -1)], mode="ground", ground=True, alpha=0.0)
    return t, y, abs(y[IX] - x_td)


def _return_summary(hist: History, s, staging_time, h0, reentry_downrange, altitude_after,
                    glide_start, landing_downrange, landing_run, takeoff_run,
                    dive_bottom=None) -> dict:
    """Summary ``return`` object (docs/summary_json.md) of a flight from its history and phase-end figures.

    ``min_reentry_altitude_km`` is the bottom of the re-entry dive: the lowest altitude of the
    re-entry phases, or ``dive_bottom`` (the dive's continuation into the turn, see _turn)
    when lower. It and ``reentry_floor_margin_km`` go below zero smoothly when the dive goes
    through the runway altitude (virtual terrain): the design is then infeasible through the
    margin, and the glide and landing report a landing where the return ended."""
    air = s.air_launch.enabled
    flying = ~np.isin(hist.segment, ["takeoff_run", "landing_run"])
    ret_mask = hist.time >= staging_time
    reentry = np.isin(hist.segment, ["reentry_1", "reentry_2", "reentry_3"])
    if not reentry.any():  # an arc that never re-enters through the phases: the whole return
        reentry = ret_mask
    h_min = float(np.min(hist.altitude[reentry]))
    if dive_bottom is not None:
        h_min = min(h_min, dive_bottom)
    return {
        "reentry_downrange_km": reentry_downrange / 1e3,
        "peak_heat_flux_kW_m2": float(np.max(hist.heat_flux[ret_mask])) / 1e3,
        "altitude_after_reentry_km": altitude_after / 1e3,
        "max_dynamic_pressure_kPa": float(np.max(hist.dynamic_pressure)) / 1e3,
        "max_load_factor": float(np.max(hist.load_factor[flying])),
        "min_reentry_altitude_km": h_min / 1e3,
        "reentry_floor_margin_km": (h_min - h0) / 1e3 - s.reentry.floor_altitude_km,
        "glide_start_downrange_km": glide_start / 1e3,
        "effective_gliding_range_km": (glide_start - landing_downrange) / 1e3
        if not air else (landing_downrange - glide_start) / 1e3,
        "downrange_at_landing_km": landing_downrange / 1e3,
        "returns_to_runway": bool(landing_downrange <= 0.0) if not air else False,
        "landing_ground_run_m": float(landing_run),
        "takeoff_ground_run_m": float(takeoff_run),
    }


def ree_cap(caps, t, t0):
    """Time left of the re-entry cap; an exhausted cap is an AnalysisError."""
    left = caps.reentry_s - (t - t0)
    if left <= 0.0:
        raise AnalysisError("first-stage trajectory, segment 'reentry': exceeded its time cap "
                            f"of {caps.reentry_s:.0f} s")
    return left
