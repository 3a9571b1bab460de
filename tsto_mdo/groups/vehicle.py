"""Vehicle model: propulsion -> planform -> geometry -> mass, with the mass loop (thesis ch. 2).

The first-stage airframe relations (Eq. 2.29-2.32) depend on the take-off mass, which
contains the dry mass they produce (Fig. 2.6). The ``mass_loop`` subgroup holds
``FirstStageMass`` and ``TakeoffMass`` and closes this cycle with the nonlinear
solver the case names (``[solver.mass_loop]``: NonlinearBlockGS or Newton), not a Python loop.

Variable names follow tsto_mdo.names: an input the case sets is named by its case key
(``first_stage.wing.panels[i].span_m`` -> ``first_stage:wing:panels:span``), its default
set from the case by :func:`~tsto_mdo.components.case_io.set_case_input_defaults`; an
output the summary reports is named by its summary key (``first_stage.dry_mass_kg`` ->
``first_stage:dry_mass``, ``first_stage.mass_breakdown_kg.wing`` ->
``first_stage:mass_breakdown:wing``); intermediate outputs follow the same pattern
(``first_stage:wing:mac``, ``first_stage:fuselage:nose_length``).
"""
from __future__ import annotations

import math

import numpy as np
import openmdao.api as om

from .. import names, registry
from ..case import CaseConfig, CaseError
from ..components.case_io import set_case_input_defaults
from ..components.geometry import GeometryComp
from ..components.mass import FirstStageMass, TakeoffMass, UpperStageMass
from ..components.planform import PlanformComp
from ..components.propulsion import PropulsionComp
from ..physics.geometry import body_shape
from ..physics.mass import FIRST_STAGE_ROWS
from ..physics.shapes import BodyShape
from ..trajectory.first_stage import FirstStageInputs
from ..trajectory.states import StageThrust

STAGES = ("first_stage", "upper_stage")


class Vehicle(om.Group):
    """Both stages' propulsion, planform, geometry and masses, mass loop converged."""

    def initialize(self):
        self.options.declare("config", types=CaseConfig)

    def setup(self):
        c = self.options["config"]
        for st in STAGES:
            engine = getattr(c, st).engine
            self.add_subsystem(f"{st}_propulsion", PropulsionComp(stage=st, **PropulsionComp.case_options(engine)),
                               promotes=["*"])
        self.add_subsystem("planform", PlanformComp(n_panels=len(c.first_stage.wing.panels)), promotes=["*"])
        self.add_subsystem("geometry", GeometryComp(**GeometryComp.case_options(c)), promotes=["*"])
        self.add_subsystem("upper_stage_mass", UpperStageMass(**UpperStageMass.case_options(c)), promotes=["*"])
        loop = self.add_subsystem("mass_loop", MassLoop(), promotes=["*"])
        loop.add_subsystem("first_stage_mass", FirstStageMass(**FirstStageMass.case_options(c)), promotes=["*"])
        # first guess of the loop: dry mass ~ 20 % of propellant (Table 4.1: 6998 / 30000 kg)
        guess = 1.2 * c.first_stage.propellant_mass_kg + 1.1 * c.upper_stage.propellant_mass_kg \
            + c.mission.payload_mass_kg
        loop.add_subsystem("takeoff_mass", TakeoffMass(initial_guess=guess), promotes=["*"])
        s = c.solver.mass_loop
        # solver.mass_loop.rtol is relative to the take-off mass, not to the first residual: every solve
        # starts from the same guess (MassLoop), so a tolerance relative to its distance from
        # the solution would stop at ~1e-8 of W_TO instead of the case's 1e-10 (the solvers see
        # residuals scaled by the outputs' ref, 1e4 kg for the take-off mass)
        tol = {"rtol": 1e-15, "atol": s.rtol * guess / 1e4}
        if s.type == "newton":
            loop.nonlinear_solver = om.NewtonSolver(solve_subsystems=False, maxiter=s.max_iterations,
                                                    iprint=-1, err_on_non_converge=True, **tol)
            loop.linear_solver = om.DirectSolver()
        else:
            loop.nonlinear_solver = om.NonlinearBlockGS(maxiter=s.max_iterations, iprint=-1,
                                                        err_on_non_converge=True, **tol)
            # derivatives through the cycle need a converged linear solve, not one pass
            loop.linear_solver = om.DirectSolver()

    def configure(self):
        set_case_input_defaults(self, self.options["config"])  # every case input, from the case


class MassLoop(om.Group):
    """The take-off-mass cycle (Fig. 2.6), solved from the same start on every run.

    ``guess_nonlinear`` restarts the solver from a guess made of the current inputs, not
    from the previous run's converged state: the loop is then a pure function of its inputs,
    so a design re-run (an optimum written to ``optimum.toml``, a DOE point on another rank)
    reproduces its result to the bit. Started from the previous state instead, the ~1e-12
    differences of the converged dry mass reach the event-driven trajectories as ~1 m of
    landing downrange and ~1 g of upper-stage propellant between two runs of one design,
    the size of the optimizer's feasibility margin.
    """

    restart_from_guess = True  # False: continue from the current state (divergence diagnosis)

    def guess_nonlinear(self, inputs, outputs, residuals):
        if not self.restart_from_guess:
            return
        # dry mass ~ 20 % of the propellant (Table 4.1: 6998 / 30000 kg)
        # (the inputs by the take-off component's own names: the mass component shares them)
        outputs["vehicle:takeoff_mass"] = (1.2 * inputs["takeoff_mass.first_stage:propellant_mass"]
                                             + inputs["takeoff_mass.upper_stage:total_mass"])


def _mass_loop(prob: om.Problem, path: str) -> MassLoop:
    """The :class:`MassLoop` of the Vehicle group at ``path`` ("": the model), by OpenMDAO's
    public ``system_iter`` (under a Vehicle it is ``mass_loop``, under a VehicleAero or a
    Mission ``vehicle.mass_loop``)."""
    pre = f"{path}." if path else ""
    return next(s for s in prob.model.system_iter(recurse=True, include_self=True, typ=MassLoop)
                if s.pathname.startswith(pre))


def mass_loop_convergence(prob: om.Problem, path: str = "") -> dict:
    """Iterations of the mass-loop solver and its final residual (absolute and relative).

    ``path`` is the Vehicle group's pathname in ``prob.model`` ("" when it is the model).
    ``closure_error_rel`` = |W_TO - (dry + propellant + upper total)| / W_TO as a check.
    The iteration count is the solver's private ``_iter_count`` (docs/architecture.md,
    "Private OpenMDAO members still used": OpenMDAO keeps no public count).
    """
    loop = _mass_loop(prob, path)
    solver = loop.nonlinear_solver
    loop.run_apply_nonlinear()
    residual = float(loop.get_nonlinear_vectors()[2].get_norm())
    pre = f"{path}." if path else ""
    w = float(prob.get_val(f"{pre}vehicle:takeoff_mass", units="kg")[0])
    parts = sum(float(prob.get_val(f"{pre}{k}", units="kg")[0]) for k in
                ("first_stage:dry_mass", "first_stage:propellant_mass", "upper_stage:total_mass"))
    return {"solver": type(solver).__name__, "iterations": int(solver._iter_count),
            "residual_norm": residual, "residual_norm_rel": residual / w,
            "closure_error_rel": abs(w - parts) / w}


def mass_loop_divergence(prob: om.Problem, path: str = "", iterations: int = 3) -> str:
    """Why the mass loop did not close: a sentence naming the Table 2.1 row that grows.

    Runs ``iterations`` more solver iterations from the failed state and compares the
    first-stage rows: when each iteration adds more take-off mass than the last (loop gain
    above 1) the airframe relations have no fixed point for this vehicle, usually because
    the fuselage mass (Eq. 2.30, growing with W_TO and with the length-to-height ratio) of
    a very slender fuselage outgrows the mass that carries it.
    """
    loop = _mass_loop(prob, path)
    pre = f"{path}." if path else ""
    get = lambda name: float(prob.get_val(f"{pre}{name}", units="kg")[0])  # noqa: E731
    rows = [f"first_stage:mass_breakdown:{r}" for r in FIRST_STAGE_ROWS]
    solver = loop.nonlinear_solver
    saved = (solver.options["maxiter"], solver.options["err_on_non_converge"])
    solver.options["maxiter"], solver.options["err_on_non_converge"] = 1, False
    loop.restart_from_guess = False  # iterate on from the failed state
    snaps = [{k: get(k) for k in rows + ["vehicle:takeoff_mass"]}]
    try:
        for _ in range(iterations):
            loop.run_solve_nonlinear()
            snaps.append({k: get(k) for k in snaps[0]})
    finally:
        solver.options["maxiter"], solver.options["err_on_non_converge"] = saved
        loop.restart_from_guess = True
    w = [s["vehicle:takeoff_mass"] for s in snaps]
    steps = np.diff(w)
    if not np.all(np.isfinite(w)) or abs(steps[-1]) <= 1e-9 * abs(w[-1]):
        return "the mass loop converges slowly from here: raise solver.mass_loop.max_iterations"
    growth = {r: snaps[-1][r] - snaps[0][r] for r in rows}
    top = max(growth, key=lambda r: abs(growth[r]))
    share = growth[top] / sum(growth.values()) if sum(growth.values()) else 1.0
    gain = steps[-1] / steps[-2] if steps[-2] else math.inf
    length = float(prob.get_val(f"{pre}first_stage:fuselage:length", units="m")[0])
    diameter = float(prob.get_val(f"{pre}first_stage:fuselage:diameter", units="m")[0])
    what = "diverges" if gain >= 1.0 else "converges slowly"
    return (f"the mass loop {what}: each iteration adds {steps[-1] / w[-1]:.1%} to the take-off mass "
            f"(now {w[-1]:.4g} kg; gain {gain:.3f} per iteration), {share:.0%} of it in the first-stage "
            f"'{top.rsplit(':', 1)[1]}' mass; the fuselage is {length:.4g} m long, {length / diameter:.0f} "
            f"diameters of {diameter:g} m")


def build_vehicle_problem(config: CaseConfig) -> om.Problem:
    """An ``om.Problem`` holding the :class:`Vehicle` of ``config`` as its model, set up.

    Call ``prob.run_model()`` (the mass loop converges inside), then
    :func:`vehicle_summary`.
    """
    prob = om.Problem(model=Vehicle(config=config), reports=False)
    prob.setup(check=False)
    return prob


def vehicle_body_shape(prob: om.Problem, path: str = "", n: int = 81) -> BodyShape:
    """Fuselage :class:`BodyShape` of a run vehicle model (for friction, wave and base drag)."""
    pre = f"{path}." if path else ""
    g = lambda name: float(prob.get_val(f"{pre}first_stage:fuselage:{name}")[0])  # noqa: E731
    return body_shape(g("length"), g("nose_length"), g("section_area"), g("section_perimeter"), n,
                      base_area=g("base_area"),
                      boattail_length=g("boattail_length"))


class VehicleAero(om.Group):
    """The Vehicle group and the mission's Aerodynamics component, promoted as in the Mission:
    the quick chain of ``tsto aero``, the first-stage studies and the benchmarks, so that
    their tables are the mission's (one builder, one set of inputs)."""

    def initialize(self):
        self.options.declare("config", types=CaseConfig)

    def setup(self):
        from ..components.aero import Aerodynamics
        c = self.options["config"]
        require_aero_backend(c)
        self.add_subsystem("vehicle", Vehicle(config=c), promotes=["*"])
        self.add_subsystem("aero", Aerodynamics(**Aerodynamics.case_options(c)), promotes=["*"])

    def configure(self):
        set_case_input_defaults(self, self.options["config"])


def require_aero_backend(c: CaseConfig) -> None:
    """A case whose vortex-lattice back end is not installed is a case-file error (exit 2)
    found at set-up, not an analysis failure later."""
    from ..aero.backend import backend_unavailable
    reason = backend_unavailable(c.aero.backend)
    if reason:
        raise CaseError(f"aero.backend = {c.aero.backend!r}: {reason}")


def vehicle_and_aero_table(config: CaseConfig):
    """Run the vehicle model of ``config`` and the mission's aerodynamics on it.

    Returns ``(problem, AeroTable)``; the problem's model is a :class:`VehicleAero`, so
    :func:`vehicle_summary` and :func:`vehicle_body_shape` read it with ``path=""``.
    """
    prob = om.Problem(model=VehicleAero(config=config), reports=False)
    prob.setup(check=False)
    prob.run_model()
    return prob, prob.model.aero.last_run


# the vehicle keys of the summary (docs/summary_json.md), each read from the model variable its
# registry entry names (tsto_mdo.registry)
VEHICLE_KEYS = registry.summary_keys("vehicle")


def vehicle_summary(prob: om.Problem, config: CaseConfig, path: str = "") -> dict:
    """The vehicle keys of the summary (docs/summary_json.md) from a run vehicle model, nested dicts.

    ``first_stage`` / ``upper_stage``: masses [kg] (``total_mass_kg`` of the first stage is
    the take-off mass, upper stage included), ``mass_breakdown_kg`` (one key per Table 2.1
    row), thrust [kN] and Isp [s] vacuum and sea level, lengths [m], wing area [m2],
    propellant mass fractions (fractions, not percent); ``mass_loop``: solver iterations
    and residual.
    """
    out = names.nest({k: names.read(prob, k, path) for k in VEHICLE_KEYS})
    fs, us = out["first_stage"], out["upper_stage"]
    fs["fuselage_layout"] = config.first_stage.fuselage.layout
    return {"case": config.case.name, "first_stage": fs, "upper_stage": us,
            "mass_loop": mass_loop_convergence(prob, path)}


def first_stage_inputs_from_case(config: CaseConfig, **overrides) -> FirstStageInputs:
    """The real chain for a case: vehicle model (masses, thrust, LE radius) -> aero table ->
    :class:`FirstStageInputs`. ``overrides`` replace fields (e.g. ``dry_mass=6998``)."""
    prob, table = vehicle_and_aero_table(config)
    val = lambda name, units=None: float(prob.get_val(name, units=units)[0])  # noqa: E731
    thrust = StageThrust(thrust_vac=val("first_stage:thrust_vac", "N"),
                         mass_flow=val("first_stage:mass_flow", "kg/s"),
                         exit_area=val("first_stage:exit_area", "m**2"),
                         quality_factor=val("first_stage:quality_factor"))
    kw = dict(dry_mass=val("first_stage:dry_mass", "kg"),
              propellant_mass=val("first_stage:propellant_mass", "kg"),
              upper_stage_mass=val("upper_stage:total_mass", "kg"), thrust=thrust, aero=table,
              nose_radius=val("first_stage:wing:le_radius", "m"), s_ref=table.s_ref,
              launch_elevation=config.mission.launch_site.elevation_m, settings=config.trajectory)
    kw.update(overrides)
    return FirstStageInputs(**kw)
