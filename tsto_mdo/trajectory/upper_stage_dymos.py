"""Upper-stage flight to orbit as an optimal-control problem (Dymos), the reference for guidance "optimal".

The same problem as :mod:`tsto_mdo.trajectory.upper_stage` (thesis section 3.2): planar,
spherical Earth, g = g0 (R_E/r)^2 (Eq. 3.14), vacuum thrust, constant mass flow, inertial
state (r, theta, V, gamma, m) from the in-plane staging state. Instead of hand-set
angle-of-attack steps the angle of attack is a free control, and the propellant is
minimised (final mass maximised) over three linked phases:

* burn 1: thrust on, alpha(t) free;
* coast: thrust off, altitude >= the coast floor at every node (path constraint);
* burn 2: thrust on, alpha(t) free but linear in time (two parameters), ending on the
  target circular orbit (r = r_t, V = sqrt(mu / r_t), gamma = 0; mu = g0 R_E^2, the
  parameter of the same field). The optimal burn 2 lasts seconds, so alpha at every node
  (as in burn 1) would give IPOPT directions of almost no effect: it then wandered without
  converging (2300 m/s, 60 deg, 120 km), while the linear law converges to the same mass.

Phase durations are free: burn 2 may shrink to a few seconds; the coast is bounded by one
period of the target orbit (apogee comes round within one period of any orbit below it).
The floor is enforced at the collocation nodes; the re-integration check (``verify``)
reports the lowest coast altitude between them. From the baseline staging states the
optimum cuts burn 1 off slightly descending (about -2 deg) and coasts round a perigee on
the floor to the apogee at the target (about 2/3 of an orbit): less gravity loss than the
step profiles, which cut off climbing. The final mass is not bounded below by dry + payload: if the loaded propellant
is too little, the solution burns virtual propellant (as ``fly_from_state`` does) and the
deficit is a negative ``propellant_remaining`` with ``reached = False``.

Equations of motion (Eq. 3.24, 3.25 with the centripetal term, as upper_stage.py):

    dr/dt = V sin(gamma),  dtheta/dt = V cos(gamma)/r,
    dV/dt = T/m - T (1 - cos alpha)/m - g sin(gamma)     (= T cos(alpha)/m - g sin(gamma)),
    dgamma/dt = T sin(alpha)/(m V) - (g/V - V/r) cos(gamma),  dm/dt = -mdot.

dV/dt is written as ideal minus the steering and gravity loss rates of
:mod:`tsto_mdo.trajectory.losses` (Eq. 3.15-3.18), and the three are integrated as
states, so the delta-V budget ideal = flight + gravity + steering holds to the
collocation's round-off.

Transcription: Radau pseudospectral (Dymos), compressed. Optimizer: IPOPT through the
project's cyipopt driver (:class:`tsto_mdo.optimizer_drivers.IpoptDriver`, PyPI
``cyipopt-wheels``, so CI has it too) when cyipopt is importable, else SLSQP
(ScipyOptimizeDriver); the result says which. The initial guess is the
cheapest of a few step-steering flights of :func:`fly_from_state` (milliseconds each).
A solve that does not converge raises om.AnalysisError with the optimizer's message.
"""
from __future__ import annotations

import contextlib
import io
import itertools
import math
import os
import tempfile
import time
from dataclasses import dataclass, field, replace

import numpy as np
import openmdao.api as om

from ..constants import G0, R_EARTH
from ..environment.gravity import gravity
from ..physics.orbits import (
    MU_EQ314,
    InPlaneState,
    VelocityTriangle,
    apsides_scalar,
    yaw_loss_estimate,
)
from .history import History
from .losses import DeltaVBudget, gravity_loss_rate, steering_loss_rate, tsiolkovsky_delta_v
from .states import StageThrust
from .upper_stage_flight import (MASS_FLOOR_FRACTION, ORBIT_TOLERANCE, UpperStageInputs, UpperStageResult,
                                 fly_from_state, inertial_staging)

PHASES = ("burn1", "coast", "burn2")
LABELS = {"burn1": "burn 1", "coast": "coast", "burn2": "burn 2"}
# Radau segments per phase (order 3). On the baseline staging state the propellant used
# is 5950.70 / 5950.61 / 5950.55 kg on (8, 8, 3) / (10, 10, 3) / (20, 12, 4): grid-converged
# to 0.2 kg. The coast (up to 2/3 of an orbit, round a low perigee) needs >= 8 segments:
# on 4 the optimizer exploits the discretisation error with a one-period coast.
DEFAULT_GRID = (16, 10, 4)
COARSE_GRID = (8, 8, 3)
ORDER = 3
BURN2_ALPHA_ORDER = 1  # burn-2 alpha: polynomial in time of this order (see module docstring)
ALPHA_LIMIT = 0.5 * math.pi  # |alpha| <= 90 deg, as the step profiles
IPOPT_TOL = 1e-6  # IPOPT tol, constraint and complementarity tolerances (scaled problem)
SLSQP_TOL = 1e-8  # SLSQP ftol on the scaled objective
MAX_ITER = 500
PRINT_LEVEL = 0  # IPOPT print_level (5 to watch the iterations)
# Step profiles tried for the initial guess: (alpha of step 1 [deg], its duration [s]),
# then +10 deg (the case's second step) until burn 1 ends.
_COLORINGS = {}  # total-derivative colorings per (grid, solver), computed once per process
GUESS_STEPS = tuple((a, d) for a in (-35.0, -25.0, -15.0, -5.0) for d in (170.0, 110.0, 60.0))


class UpperStageODE(om.ExplicitComponent):
    """Planar upper-stage dynamics (see module docstring) at ``num_nodes`` nodes, with the
    loss rates of Eq. 3.15-3.18 and the altitude; analytic partials, diagonal per node."""

    def initialize(self):
        self.options.declare("num_nodes", types=int)

    def setup(self):
        nn = self.options["num_nodes"]
        for name, units in (("r", "m"), ("V", "m/s"), ("gamma", "rad"), ("m", "kg"), ("alpha", "rad")):
            self.add_input(name, val=np.ones(nn), units=units)
        # thrust and mass flow are constant per phase (static parameters; 0 when coasting)
        self.add_input("thrust", val=0.0, units="N")
        self.add_input("mass_flow", val=0.0, units="kg/s")
        outputs = (("r_dot", "m/s"), ("theta_dot", "rad/s"), ("V_dot", "m/s**2"),
                   ("gamma_dot", "rad/s"), ("m_dot", "kg/s"), ("h", "m"),
                   ("gravity_loss_rate", "m/s**2"), ("steering_loss_rate", "m/s**2"),
                   ("ideal_rate", "m/s**2"))
        for name, units in outputs:
            self.add_output(name, val=np.zeros(nn), units=units)
        ar = np.arange(nn)
        zeros = np.zeros(nn, int)
        node_wise = {"r_dot": ("V", "gamma"), "theta_dot": ("r", "V", "gamma"),
                     "V_dot": ("r", "gamma", "m", "alpha"), "gamma_dot": ("r", "V", "gamma", "m", "alpha"),
                     "h": ("r",), "gravity_loss_rate": ("r", "gamma"),
                     "steering_loss_rate": ("m", "alpha"), "ideal_rate": ("m",)}
        for out, ins in node_wise.items():
            for inp in ins:
                self.declare_partials(out, inp, rows=ar, cols=ar)
        for out in ("V_dot", "gamma_dot", "steering_loss_rate", "ideal_rate"):
            self.declare_partials(out, "thrust", rows=ar, cols=zeros)
        self.declare_partials("m_dot", "mass_flow", rows=ar, cols=zeros, val=-1.0)
        self.declare_partials("h", "r", rows=ar, cols=ar, val=1.0)

    def compute(self, inputs, outputs):
        r, v, gam, m, alpha = (inputs[k] for k in ("r", "V", "gamma", "m", "alpha"))
        thrust = inputs["thrust"][0]
        g = gravity(r - R_EARTH)  # Eq. 3.14
        ideal = thrust / m
        steer = steering_loss_rate(thrust, alpha, m)  # Eq. 3.18
        grav = gravity_loss_rate(g, gam)  # Eq. 3.16
        outputs["r_dot"] = v * np.sin(gam)
        outputs["theta_dot"] = v * np.cos(gam) / r
        outputs["V_dot"] = ideal - steer - grav  # = T cos(alpha)/m - g sin(gamma), Eq. 3.24
        outputs["gamma_dot"] = thrust * np.sin(alpha) / (m * v) - (g / v - v / r) * np.cos(gam)  # Eq. 3.25
        outputs["m_dot"] = -inputs["mass_flow"][0] * np.ones_like(r)
        outputs["h"] = r - R_EARTH
        outputs["gravity_loss_rate"] = grav
        outputs["steering_loss_rate"] = steer
        outputs["ideal_rate"] = ideal

    def compute_partials(self, inputs, partials):
        r, v, gam, m, alpha = (inputs[k] for k in ("r", "V", "gamma", "m", "alpha"))
        thrust = inputs["thrust"][0]
        g = gravity(r - R_EARTH)
        dg_dr = -2.0 * g / r
        sg, cg, sa, ca = np.sin(gam), np.cos(gam), np.sin(alpha), np.cos(alpha)
        partials["r_dot", "V"] = sg
        partials["r_dot", "gamma"] = v * cg
        partials["theta_dot", "r"] = -v * cg / r ** 2
        partials["theta_dot", "V"] = cg / r
        partials["theta_dot", "gamma"] = -v * sg / r
        partials["gravity_loss_rate", "r"] = dg_dr * sg
        partials["gravity_loss_rate", "gamma"] = g * cg
        partials["steering_loss_rate", "m"] = -thrust * (1.0 - ca) / m ** 2
        partials["steering_loss_rate", "alpha"] = thrust * sa / m
        partials["steering_loss_rate", "thrust"] = (1.0 - ca) / m
        partials["ideal_rate", "m"] = -thrust / m ** 2
        partials["ideal_rate", "thrust"] = 1.0 / m
        partials["V_dot", "r"] = -dg_dr * sg
        partials["V_dot", "gamma"] = -g * cg
        partials["V_dot", "m"] = -thrust * ca / m ** 2
        partials["V_dot", "alpha"] = -thrust * sa / m
        partials["V_dot", "thrust"] = ca / m
        partials["gamma_dot", "r"] = -(dg_dr / v + v / r ** 2) * cg
        partials["gamma_dot", "V"] = -thrust * sa / (m * v ** 2) + (g / v ** 2 + 1.0 / r) * cg
        partials["gamma_dot", "gamma"] = (g / v - v / r) * sg
        partials["gamma_dot", "m"] = -thrust * sa / (m ** 2 * v)
        partials["gamma_dot", "alpha"] = thrust * ca / (m * v)
        partials["gamma_dot", "thrust"] = sa / (m * v)


@dataclass(frozen=True)
class DymosUpperStageResult(UpperStageResult):
    """:class:`UpperStageResult` of an optimal-control solve, with how it was solved."""
    solver: str = ""  # "IPOPT (cyipopt)" or "SLSQP (ScipyOptimizeDriver)"
    info: dict = field(default_factory=dict, compare=False)  # grid, iterations, wall time, guess


def ipopt_available() -> bool:
    """True if cyipopt (PyPI ``cyipopt-wheels``, the ``opt`` extra) is importable: the
    project's own IPOPT driver then runs the reference, here and in CI alike."""
    try:
        import cyipopt  # noqa: F401
    except ImportError:
        return False
    return True


def _driver(optimizer: str | None):
    use_ipopt = ipopt_available() if optimizer is None else optimizer == "IPOPT"
    if use_ipopt:
        # the project's cyipopt driver (no pyOptSparse needed; a base module of the package,
        # below the trajectories); imported here, where it is used: it needs cyipopt
        from ..optimizer_drivers import IpoptDriver
        drv = IpoptDriver()
        # mostly the settings the Dymos documentation suggests for pseudospectral problems
        drv.opt_settings.update({"print_level": PRINT_LEVEL,
                                 "tol": IPOPT_TOL, "constr_viol_tol": IPOPT_TOL, "compl_inf_tol": IPOPT_TOL,
                                 "acceptable_tol": 10 * IPOPT_TOL, "max_iter": MAX_ITER, "mu_init": 1e-3,
                                 "nlp_scaling_method": "gradient-based", "alpha_for_y": "safer-min-dual-infeas",
                                 "mu_strategy": "adaptive", "bound_mult_init_method": "mu-based"})
        name = "IPOPT (cyipopt)"
    elif optimizer in (None, "SLSQP"):
        drv = om.ScipyOptimizeDriver(optimizer="SLSQP", tol=SLSQP_TOL, maxiter=MAX_ITER, disp=False)
        name = "SLSQP (ScipyOptimizeDriver)"
    else:
        raise ValueError(f"optimizer = {optimizer!r}: allowed None (auto), 'IPOPT', 'SLSQP'")
    drv.declare_coloring(show_summary=False, show_sparsity=False)
    return drv, name


def _build(grid, r_t, v_t, floor_altitude, m_floor, optimizer, work_dir):
    import dymos as dm
    prob = om.Problem(reports=False, work_dir=work_dir)
    period = 2.0 * math.pi * math.sqrt(r_t ** 3 / MU_EQ314)
    traj = prob.model.add_subsystem("traj", dm.Trajectory())
    added = {}  # the phases as add_phase returns them
    for name, nseg in zip(PHASES, grid):
        powered = name != "coast"
        ph = added[name] = traj.add_phase(name, dm.Phase(ode_class=UpperStageODE,
                                           transcription=dm.Radau(num_segments=nseg, order=ORDER,
                                                                  compressed=True)))
        if name == "burn1":
            ph.set_time_options(fix_initial=True, duration_bounds=(1.0, 1e4), duration_ref=100.0, units="s")
        else:
            # the coast reaches apogee within one period (of an orbit below the target)
            ph.set_time_options(initial_bounds=(1.0, 2e4), initial_ref=1000.0,
                                duration_bounds=(0.1, period if name == "coast" else 1e4),
                                duration_ref=1000.0 if name == "coast" else 100.0, units="s")
        first = name == "burn1"
        ph.add_state("r", rate_source="r_dot", units="m", fix_initial=first, lower=R_EARTH,
                     ref0=R_EARTH, ref=r_t, defect_ref=1e4)
        ph.add_state("theta", rate_source="theta_dot", units="rad", fix_initial=first, ref=1.0, defect_ref=0.1)
        ph.add_state("V", rate_source="V_dot", units="m/s", fix_initial=first, lower=10.0, ref=1e3, defect_ref=1e2)
        ph.add_state("gamma", rate_source="gamma_dot", units="rad", fix_initial=first,
                     lower=-0.5 * math.pi, upper=0.5 * math.pi, ref=1.0, defect_ref=0.1)
        ph.add_state("m", rate_source="m_dot", units="kg", fix_initial=first, lower=m_floor,
                     ref=1e3, defect_ref=1e2)
        for s in ("gravity_loss", "steering_loss", "ideal_dv"):
            ph.add_state(s, rate_source={"gravity_loss": "gravity_loss_rate", "steering_loss":
                                         "steering_loss_rate", "ideal_dv": "ideal_rate"}[s],
                         units="m/s", fix_initial=first, ref=1e3, defect_ref=1e2)
        ph.add_parameter("thrust", units="N", opt=False, static_target=True)
        ph.add_parameter("mass_flow", units="kg/s", opt=False, static_target=True)
        if name == "burn1":
            ph.add_control("alpha", units="rad", opt=True, lower=-ALPHA_LIMIT, upper=ALPHA_LIMIT,
                           continuity=True, rate_continuity=True, ref=1.0)
        elif powered:
            ph.add_control("alpha", units="rad", opt=True, lower=-ALPHA_LIMIT, upper=ALPHA_LIMIT,
                           control_type="polynomial", order=BURN2_ALPHA_ORDER, ref=1.0)
        else:
            ph.add_path_constraint("h", lower=floor_altitude, ref=1e5, units="m")
        ph.add_timeseries_output("h", units="m")
    burn2 = added["burn2"]
    burn2.add_boundary_constraint("r", loc="final", equals=r_t, ref=1e4, units="m")
    burn2.add_boundary_constraint("V", loc="final", equals=v_t, ref=10.0, units="m/s")
    burn2.add_boundary_constraint("gamma", loc="final", equals=0.0, ref=1e-3, units="rad")
    burn2.add_objective("m", loc="final", ref=-1e3)
    traj.link_phases(list(PHASES), vars=["*"])
    prob.driver, solver = _driver(optimizer)
    key = (grid, solver)
    if key in _COLORINGS:  # the total-derivative sparsity depends on the grid only
        prob.driver.use_fixed_coloring(_COLORINGS[key])
    prob.setup()
    return prob, traj, solver, key


def _guess_flight(state, m0, m_burnout, thrust, orbit_altitude, floor):
    """(cheapest flyable step profile of GUESS_STEPS with history or None, last failure)."""
    best, why = None, ""
    for a, d in GUESS_STEPS:
        try:
            res = fly_from_state(state, m0, m_burnout, thrust, orbit_altitude,
                                 (math.radians(a), math.radians(10.0)), (d, 1e4), floor,
                                 keep_history=True)
        except om.AnalysisError as exc:
            why = str(exc)
            continue
        if best is None or res.propellant_remaining > best.propellant_remaining:
            best = res
    return best, why


def _phase(traj, name: str):
    """The trajectory's phase ``name`` (OpenMDAO's public system_iter over its phases group)."""
    return next(p for p in traj.phases.system_iter(recurse=False) if p.name == name)


def _set_guess(prob, traj, guess: UpperStageResult, thrust: StageThrust):
    h = guess.history
    t = h.time - h.time[0]
    for name in PHASES:
        ph = _phase(traj, name)
        mask = h.segment == LABELS[name]
        tt = t[mask]
        if tt.size < 2 or tt[-1] - tt[0] < 0.5:  # a (nearly) empty segment: a short stub at the end
            t0 = t[np.flatnonzero(h.segment == LABELS[PHASES[PHASES.index(name) - 1]])[-1]]
            idx = np.flatnonzero(t <= t0)[-1]
            tt, sel = np.array([t0, t0 + 2.0]), np.array([idx, idx])
        else:
            sel = np.flatnonzero(mask)
        ph.set_time_val(initial=tt[0], duration=tt[-1] - tt[0])
        r = h.altitude[sel] + R_EARTH
        ph.set_state_val("r", r, time_vals=tt)
        ph.set_state_val("theta", h.downrange[sel] / R_EARTH, time_vals=tt)
        ph.set_state_val("V", h.velocity[sel], time_vals=tt)
        ph.set_state_val("gamma", h.gamma[sel], time_vals=tt)
        ph.set_state_val("m", h.mass[sel], time_vals=tt)
        # losses: the guess flight's totals spread linearly (the solver makes them consistent)
        frac = np.interp(tt, [0.0, t[-1]], [0.0, 1.0])
        b = guess.budget
        for s, tot in (("gravity_loss", b.gravity_loss), ("steering_loss", b.steering_loss),
                       ("ideal_dv", b.total)):
            ph.set_state_val(s, tot * frac, time_vals=tt)
        powered = name != "coast"
        ph.set_parameter_val("thrust", thrust.thrust_vac if powered else 0.0, units="N")
        ph.set_parameter_val("mass_flow", thrust.mass_flow if powered else 0.0, units="kg/s")
        if powered:
            ph.set_control_val("alpha", h.alpha[sel], time_vals=tt)


def simulate_upper_stage_dymos(inputs: UpperStageInputs, keep_history: bool = True,
                               **kw) -> DymosUpperStageResult:
    """:func:`fly_dymos` from the Earth-relative staging state of ``inputs`` (the Fig. 3.7
    conversion, :func:`~tsto_mdo.trajectory.upper_stage_flight.inertial_staging`); the
    steering of ``inputs`` is not used."""
    state0, tri, m0, m_burnout = inertial_staging(inputs)
    st = inputs.staging
    return fly_dymos(state0, m0, m_burnout, inputs.thrust,
                     inputs.orbit_altitude, inputs.coast_floor_altitude, keep_history=keep_history,
                     t_offset=st.time, heading=tri.inertial_azimuth, inclination=inputs.orbit_inclination,
                     triangle=tri, **kw)


@contextlib.contextmanager
def _scratch_workdir():
    """A temporary work directory for the problem's outputs (coloring, IPOPT.out), which
    OpenMDAO writes under the current directory by default; given to the Problem as its
    ``work_dir`` (the process environment is left alone)."""
    with tempfile.TemporaryDirectory(prefix="tsto_dymos_") as tmp:
        yield tmp


def _keep_coloring(prob, key) -> None:
    """Cache the total coloring the driver computed for ``key``: OpenMDAO saves a dynamic
    coloring to ``driver.get_coloring_fname()`` (in the problem's work directory), read back
    with ``Coloring.load`` (a coloring given by ``use_fixed_coloring`` writes no file)."""
    from openmdao.utils.coloring import Coloring
    fname = prob.driver.get_coloring_fname(mode="output")
    if key not in _COLORINGS and os.path.isfile(fname):
        _COLORINGS[key] = Coloring.load(fname)


def _timeseries(prob, name, key):
    return prob.get_val(f"traj.{name}.timeseries.{key}").ravel()


def fly_dymos(state: InPlaneState, m0: float, m_burnout: float, thrust: StageThrust,
              orbit_altitude: float, coast_floor_altitude: float = 80e3, *, keep_history: bool = True,
              t_offset: float = 0.0, heading: float = 0.0, inclination: float = math.nan,
              triangle: VelocityTriangle | None = None, grid: tuple[int, int, int] = DEFAULT_GRID,
              optimizer: str | None = None, guess: UpperStageResult | None = None,
              verify: bool = False) -> DymosUpperStageResult:
    """Least-propellant flight burn 1 -> coast -> burn 2 from an inertial in-plane ``state``
    to the circular orbit at ``orbit_altitude``, steering free (Dymos, see module docstring).

    Arguments as :func:`fly_from_state`; ``grid`` = Radau segments of (burn 1, coast,
    burn 2); ``optimizer`` None picks IPOPT if available, else SLSQP; ``guess`` a
    ``fly_from_state`` result with history to start from (default: the cheapest of
    GUESS_STEPS). Raises om.AnalysisError if no initial guess can be flown or the
    optimizer does not converge.
    """
    if state.radius < R_EARTH:
        raise om.AnalysisError(f"upper stage (dymos): staging altitude {(state.radius - R_EARTH) / 1e3:.2f} km "
                               "is below the ground (must be >= 0)")
    if len(grid) != 3 or min(grid) < 1:
        raise ValueError(f"grid = {grid}: three segment counts >= 1 (burn 1, coast, burn 2)")
    wall0 = time.perf_counter()
    r_t = R_EARTH + orbit_altitude
    v_t = math.sqrt(MU_EQ314 / r_t)
    if guess is None:
        guess, why = _guess_flight(state, m0, m_burnout, thrust, orbit_altitude, coast_floor_altitude)
        if guess is None:
            raise om.AnalysisError(f"upper stage (dymos): no initial guess: none of the {len(GUESS_STEPS)} step "
                                   "profiles of GUESS_STEPS can be flown from this staging state "
                                   f"(the last: {why})")
    elif guess.history is None or guess.initial_state != state or guess.history.mass[0] != m0:
        raise ValueError("guess: a fly_from_state result from this state and m0 with keep_history=True is needed")
    with _scratch_workdir() as work_dir:
        prob, traj, solver, key = _build(tuple(grid), r_t, v_t, coast_floor_altitude,
                                         MASS_FLOOR_FRACTION * m_burnout, optimizer, work_dir)
        _set_guess(prob, traj, guess, thrust)  # also the fixed initial state: the guess starts there
        try:
            result = prob.run_driver()
        except om.AnalysisError as exc:
            raise om.AnalysisError(f"upper stage (dymos, {solver}): {exc}") from None
        _keep_coloring(prob, key)
        if not result.success:
            raise om.AnalysisError(f"upper stage (dymos, {solver}): the optimizer did not converge "
                                   f"({result.exit_status}; {result.iter_count} iterations)")
        out = _result(prob, state, m0, m_burnout, thrust, r_t, inclination, triangle, t_offset, heading,
                      keep_history, solver)
        info = {"grid": tuple(grid), "order": ORDER, "iterations": result.iter_count,
                "model_evaluations": result.model_evals,
                "guess_propellant_used_kg": m0 - m_burnout - guess.propellant_remaining,
                "optimizer_message": result.exit_status}
        if verify:
            info.update(_verify(traj))
    info["wall_time_s"] = time.perf_counter() - wall0
    # an "rhs evaluation" here evaluates the ODE at every node of the three phases
    return replace(out, info=info, rhs_evaluations=result.model_evals)


STATES = ("r", "theta", "V", "gamma", "m", "gravity_loss", "steering_loss", "ideal_dv")


def _verify(traj) -> dict:
    """Transcription check: integrate the ODE (Dymos simulate: solve_ivp RK45, rtol 1e-9) under the solution's
    interpolated steering, each phase starting where the previous simulated phase ended
    (Dymos' simulate starts every phase from its collocated state, so the chaining is done
    here), and report the orbit reached and the final-state differences."""
    with contextlib.redirect_stdout(io.StringIO()):  # Dymos prints "Simulating trajectory"
        # RK45, rtol = atol = 1e-9 (the Dymos defaults); outputs at 10 times per segment
        sim = traj.simulate(times_per_seg=10, reports=False)
    for prev, nxt in itertools.pairwise(PHASES):
        for k in STATES:
            sim.set_val(f"traj.phases.{nxt}.integrator.states:{k}",
                        sim.get_val(f"traj.phases.{prev}.integrator.states_out:{k}")[-1])
        sim.run_model()
    end = {k: float(sim.get_val(f"traj.phases.burn2.integrator.states_out:{k}")[-1, 0]) for k in STATES}
    ra, rp = apsides_scalar(end["r"], end["V"], end["gamma"])
    col = {k: float(_phase(traj, "burn2").get_val(f"timeseries.{k}")[-1, 0]) for k in STATES}
    return {"simulated_apogee_altitude": ra - R_EARTH, "simulated_perigee_altitude": rp - R_EARTH,
            "simulated_min_coast_altitude": float(np.min(sim.get_val("traj.coast.timeseries.h", units="m"))),
            "simulated_final_radius_error_m": end["r"] - col["r"],
            "simulated_final_speed_error_m_s": end["V"] - col["V"]}


def _result(prob, state0, m0, m_burnout, thrust, r_t, inclination, tri, t_offset, heading,
            keep_history, solver) -> DymosUpperStageResult:
    ts = {name: {k: _timeseries(prob, name, k) for k in
                 ("time", "r", "theta", "V", "gamma", "m", "gravity_loss", "steering_loss", "ideal_dv", "h")}
          for name in PHASES}
    for name in ("burn1", "burn2"):
        ts[name]["alpha"] = _timeseries(prob, name, "alpha")
    ts["coast"]["alpha"] = np.zeros_like(ts["coast"]["time"])
    end = {k: ts["burn2"][k][-1] for k in ts["burn2"]}
    m_end = float(end["m"])
    remaining = m_end - m_burnout
    ins_a, ins_p = apsides_scalar(end["r"], end["V"], end["gamma"])
    ach_a, ach_p = ins_a, ins_p
    if remaining < 0.0:  # orbit achieved with the real propellant: at burnout (nodes interpolated)
        ach_a, ach_p = _burnout_apsides(ts, m_burnout)
    budget = DeltaVBudget(flight_velocity=float(end["V"] - state0.velocity),
                          gravity_loss=float(end["gravity_loss"]), aerodynamic_loss=0.0,
                          pressure_loss=0.0, steering_loss=float(end["steering_loss"]),
                          total=float(end["ideal_dv"]))
    dur = {name: float(ts[name]["time"][-1] - ts[name]["time"][0]) for name in PHASES}
    c = ts["coast"]
    history = None
    if keep_history:
        history = History()
        for name in PHASES:
            s = ts[name]
            n = s["time"].size
            f = thrust.thrust_vac if name != "coast" else 0.0
            zero = np.zeros(n)
            history.append(LABELS[name], time=s["time"] + t_offset, altitude=s["h"], velocity=s["V"],
                           gamma=s["gamma"], downrange=R_EARTH * s["theta"], mass=s["m"], alpha=s["alpha"],
                           mach=zero, dynamic_pressure=zero, load_factor=f / (s["m"] * G0), heat_flux=zero,
                           heading=np.full(n, heading), thrust=np.full(n, f))
    return DymosUpperStageResult(
        reached=bool(remaining >= 0.0 and abs(ach_a - r_t) <= ORBIT_TOLERANCE
                     and abs(ach_p - r_t) <= ORBIT_TOLERANCE),
        apogee_altitude=ach_a - R_EARTH, perigee_altitude=ach_p - R_EARTH, inclination=inclination,
        propellant_remaining=float(remaining), propellant_mass_fraction=(m0 - m_burnout) / m0,
        budget=budget, ideal_delta_v_rocket=float(tsiolkovsky_delta_v(thrust.isp_vac, m0, m_end)),
        gravity_loss_coast=float(c["gravity_loss"][-1] - c["gravity_loss"][0]),
        insertion_apogee_altitude=ins_a - R_EARTH, insertion_perigee_altitude=ins_p - R_EARTH,
        burn1_duration=dur["burn1"], coast_duration=dur["coast"], burn2_duration=dur["burn2"],
        initial_state=state0, triangle=tri,
        yaw_loss_estimate=yaw_loss_estimate(state0.cross_track_velocity, budget.total),
        staging_time=t_offset, rhs_evaluations=0, min_altitude=float(np.min(c["h"])),
        cutoff_flight_path_angle=float(ts["burn1"]["gamma"][-1]), history=history, solver=solver)


def _burnout_apsides(ts, m_burnout):
    """Apsides where the mass reaches dry + payload, linear between the timeseries nodes."""
    for name in ("burn1", "burn2"):
        s = ts[name]
        k = np.flatnonzero(s["m"] < m_burnout)
        if k.size:
            j = int(k[0])
            if j == 0:
                return apsides_scalar(s["r"][0], s["V"][0], s["gamma"][0])
            w = (s["m"][j - 1] - m_burnout) / (s["m"][j - 1] - s["m"][j])
            y = [(1 - w) * s[q][j - 1] + w * s[q][j] for q in ("r", "V", "gamma")]
            return apsides_scalar(*y)
    s = ts["burn2"]
    return apsides_scalar(s["r"][-1], s["V"][-1], s["gamma"][-1])
