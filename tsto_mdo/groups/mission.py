"""The whole mission as one OpenMDAO model: vehicle -> aerodynamics -> first stage -> upper stage.

::

    Mission
      vehicle            Vehicle group (propulsion, planform, geometry, mass loop + solver)
      first_stage_flight group, FD semi-totals (see below)
        aero             Aerodynamics: CL/CD(Mach, alpha) tables from the geometry
        first_stage_trajectory
      upper_stage_trajectory
      size_to_orbit      BalanceComp (optional): upper-stage propellant so that 0 kg is left

Every variable is named by the key that a user reads or sets (tsto_mdo.names): the case
key of an input (``trajectory.staging_flight_path_angle_deg`` ->
``trajectory:staging_flight_path_angle``), the summary key of an output
(``return.downrange_at_landing_km`` -> ``return:downrange_at_landing``). Every subsystem is
promoted whole, so the connections are the names themselves. The optimizer's design
variables, the DOE's factors, the constraints and the objective are those keys; which of
them the model has is asked of the model (:func:`tsto_mdo.names.model_names`).

Derivatives. OpenMDAO assembles the model's total derivatives (``prob.compute_totals``)
from the partials of its parts: the vehicle's are analytic or complex step (the mass
loop's linear system solved by a DirectSolver); the upper stage's, with guidance
"optimal", are its exact sensitivities (envelope theorem and KKT conditions of its inner
steering solve, :mod:`tsto_mdo.trajectory.upper_stage_sensitivity`), with the steps its
finite differences at the fixed steps. The first-stage trajectory is an event-driven
simulation depending on the ~3500 cells of the aero tables; differencing it cell by cell
would cost thousands of simulations, so ``first_stage_flight`` (aero + first-stage
trajectory) is differenced as one block with respect to its ~25 geometric and mass inputs
(``approx_totals``, ``FIRST_STAGE_APPROX``): each column is one table build (cached while
the geometry is unchanged) plus one simulation. Measured on the baseline with guidance
"optimal" (tests/test_mission.py): the totals of the landing downrange and the propellant
remaining w.r.t. the staging angle and both propellant masses within 3.6e-3 of central
differences of the whole model, the propellant mass fraction within 1e-6.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any, NamedTuple

import openmdao.api as om

from .. import names
from ..case import CaseConfig, CaseError
from ..components.aero import Aerodynamics
from ..components.case_io import case_input_keys, set_case_input_defaults
from ..components.discipline import DisciplineComponent, DisciplineGroup, DisciplineLog
from ..components.first_stage_trajectory import FirstStageTrajectoryComp
from ..components.upper_stage_trajectory import UpperStageTrajectory
from .vehicle import Vehicle, require_aero_backend

from ..registry import LIMITS  # noqa: F401  (the case's optional [limits], read here by tsto_mdo.drivers.close)


# the mission's disciplines: each class with the mixin that times its evaluations, records
# whether they completed and names it in its failures (components/discipline.py)
class VehicleDiscipline(DisciplineGroup, Vehicle):
    discipline, starts_run = "vehicle", True


class AeroDiscipline(DisciplineComponent, Aerodynamics):
    discipline = "aero"


class FirstStageDiscipline(DisciplineComponent, FirstStageTrajectoryComp):
    discipline = "first_stage_trajectory"
    fd_runs = 0  # runs inside first_stage_flight's finite differences (FIRST_STAGE_APPROX)

    def compute(self, inputs, outputs):
        self.fd_runs += bool(self.under_approx)
        super().compute(inputs, outputs)


class UpperStageDiscipline(DisciplineComponent, UpperStageTrajectory):
    discipline = "upper_stage_trajectory"


# Semi-total finite differences of first_stage_flight (aero tables + first-stage flight),
# chosen by a noise study on the baseline with guidance "optimal": totals of the landing
# downrange and the upper-stage propellant remaining w.r.t. the staging angle and both
# propellant masses against central differences of the whole model at two steps (0.1 and
# 0.025 deg, 80 and 20 kg, 40 and 10 kg; those agree to <= 2.7e-3). Worst error against
# the wider one (relative step): forward 1e-5: 120 % (noise); forward 1e-4 (the former
# choice): 3 %; forward 1e-3: 1.5 %; forward 3e-3: 3.6e-3; central 1e-5: 13 %; central
# 1e-4: 7 %; central 1e-3: 0.75 %; central 3e-3: 1.5e-3; central 1e-2: 2e-3. The
# first-stage flight is smooth only down to ~1e-4 relative changes of its inputs, hence
# the large step. Forward 3e-3: one flight per column like the former choice, ten times
# more accurate; central 3e-3 halves the error again at twice the flights.
FIRST_STAGE_APPROX = dict(method="fd", step=3e-3, step_calc="rel_avg", form="forward")


class Mission(om.Group):
    """Vehicle, aerodynamics and both trajectories of a case, with objective and constraints."""

    def initialize(self):
        self.options.declare("config", types=CaseConfig)
        self.options.declare("upper_stage_partials_of", default=None, types=(tuple, type(None)),
                             desc="guidance 'optimal': the upper-stage outputs that get partials "
                                  "(UpperStageTrajectory option partials_of; None: all)")
        self.options.declare("first_stage_fd", default=None, types=(dict, type(None)),
                             desc="approx_totals settings of first_stage_flight (None: FIRST_STAGE_APPROX; "
                                  "tsto optimize passes the case's optimize.fd_step and fd_form)")
        self.discipline_log = DisciplineLog()  # wall time and completion of each discipline

    @property
    def timing(self):
        """Discipline -> accumulated wall time [s] of its evaluations and linearisations."""
        return self.discipline_log.timing

    def setup(self):
        c = self.options["config"]
        require_aero_backend(c)
        coupled_q = c.solver.couple_dive_pressure

        veh = self.add_subsystem("vehicle", VehicleDiscipline(config=c), promotes=["*"])
        flight = self.add_subsystem("first_stage_flight", om.Group(), promotes=["*"])
        aero = flight.add_subsystem(
            "aero", AeroDiscipline(**Aerodynamics.case_options(c)), promotes=["*"])
        fs = flight.add_subsystem(
            "first_stage_trajectory", FirstStageDiscipline(**FirstStageTrajectoryComp.case_options(c)),
            promotes=["*"])
        flight.approx_totals(**(self.options["first_stage_fd"] or FIRST_STAGE_APPROX))
        if coupled_q:  # second cycle: q_L of Eq. 2.30 = the trajectory's maximum q
            self.connect("return:max_dynamic_pressure", "first_stage:structure:dive_dynamic_pressure")

        _check_guidance(c)
        us = self.add_subsystem(
            "upper_stage_trajectory",
            UpperStageDiscipline(n_steps=len(c.upper_stage.steering),
                                 end_on_gamma=tuple(s.end_flight_path_angle_deg != "none"
                                                    for s in c.upper_stage.steering),
                                 northbound=c.mission.launch_heading == "north",
                                 coast_floor_altitude=c.upper_stage.coast_floor_altitude_km * 1e3,
                                 guidance=c.upper_stage.guidance,
                                 partials_of=self.options["upper_stage_partials_of"]),
            promotes=["*"])

        if c.solver.size_to_orbit:
            bal = self.add_subsystem("size_to_orbit", om.BalanceComp(), promotes=["*"])
            bal.add_balance("upper_stage:propellant_mass", units="kg", lhs_name="upper_stage:propellant_remaining",
                            rhs_val=0.0, val=c.upper_stage.propellant_mass_kg, lower=1.0,
                            ref=1000.0, res_ref=10.0,
                            eq_units="kg")

        for comp in (veh, aero, fs, us):
            comp.log = self.discipline_log

        if coupled_q or c.solver.size_to_orbit:
            if c.solver.size_to_orbit:
                newton = om.NewtonSolver(solve_subsystems=True, maxiter=c.solver.mission_loop.max_iterations,
                                         rtol=c.solver.mission_loop.rtol, atol=1e-3, iprint=2,  # progress: one line per iteration
                                         err_on_non_converge=True)
                newton.linesearch = om.BoundsEnforceLS()
                self.nonlinear_solver = newton
                self.linear_solver = om.DirectSolver()
            else:
                self.nonlinear_solver = om.NonlinearBlockGS(maxiter=c.solver.mission_loop.max_iterations,
                                                            rtol=c.solver.mission_loop.rtol, iprint=0,
                                                            err_on_non_converge=True)

    def ran(self, discipline: str) -> bool:
        """Whether ``discipline`` (one of ``DISCIPLINES``) completed in the last run."""
        return self.discipline_log.ran(discipline)

    def configure(self):
        c = self.options["config"]
        # every case input's default from the case, except those a model output sets here
        skip = (("upper_stage:propellant_mass",) if c.solver.size_to_orbit else ()) + (
            ("first_stage:structure:dive_dynamic_pressure",) if c.solver.couple_dive_pressure else ())
        set_case_input_defaults(self, c, skip=skip)


def _check_guidance(c: CaseConfig):
    """Case errors of ``upper_stage.guidance`` found before anything runs."""
    g = c.upper_stage.guidance
    if g != "steps" and c.upper_stage.steering:
        raise CaseError(f"upper_stage.steering: {len(c.upper_stage.steering)} steps given, but guidance = "
                        f"\"{g}\" chooses its own steering and flies none; remove them or use "
                        "guidance = \"steps\" (steps inherited through 'extends' need no removal)")
    if g == "dymos" and importlib.util.find_spec("tsto_mdo.trajectory.upper_stage_dymos") is None:
        raise CaseError("upper_stage.guidance = \"dymos\": the Dymos reference solver "
                        "(tsto_mdo/trajectory/upper_stage_dymos.py) is not part of this installation; "
                        "use guidance = \"optimal\" or \"steps\"")


DISCIPLINES = ("vehicle", "aero", "first_stage_trajectory", "upper_stage_trajectory")  # order of a run


def mission_names(config: CaseConfig) -> tuple[dict, set[str]]:
    """(case keys, as ``[i]`` templates, that are inputs of the case's Mission -> their value
    rule or None; promoted output names): what a design variable, DOE factor, objective or
    constraint may name. Asked of the model itself (one set-up, no run), so no list is kept
    by hand. Under MPI it is set up on the rank's own COMM_SELF."""
    from openmdao.utils.mpi import MPI
    prob = om.Problem(model=Mission(config=config), reports=False, **({"comm": MPI.COMM_SELF} if MPI else {}))
    prob.setup(check=False)
    return case_input_keys(prob.model), set(names.model_names(prob, "output"))


def build_mission_problem(config: CaseConfig, *, recorder_path: str | Path | None = None,
                          comm=None, upper_stage_partials_of: tuple | None = None) -> om.Problem:
    """An ``om.Problem`` with the :class:`Mission` of ``config`` as its model, set up
    (``comm``: its MPI communicator, default OpenMDAO's; ``upper_stage_partials_of``: see
    :class:`Mission`)."""
    prob = om.Problem(model=Mission(config=config, upper_stage_partials_of=upper_stage_partials_of),
                      reports=False, **({"comm": comm} if comm else {}))
    if recorder_path is not None:
        rec = om.SqliteRecorder(str(recorder_path))
        prob.add_recorder(rec)
        prob.recording_options["includes"] = ["*"]
        prob.recording_options["record_inputs"] = True
    prob.setup(check=False)
    return prob


def first_stage_fd_runs(prob: om.Problem) -> int:
    """Runs of the first-stage flight inside first_stage_flight's finite differences so far."""
    return prob.model.first_stage_flight.first_stage_trajectory.fd_runs


class MissionHistories(NamedTuple):
    """What the last run computed beyond its outputs: the aero table (polar plots) and both
    trajectories' results with their time histories (trajectory plots, reproduction rows)."""
    aero_table: Any
    first_stage: Any
    upper_stage: Any


def mission_histories(prob: om.Problem) -> MissionHistories:
    """The one channel for histories: each discipline keeps the full result of its last
    non-differencing evaluation as ``last_run`` (None if it has not completed one). Every
    figure of the summary is an output instead (tsto_mdo.reporting.mission_summary)."""
    m = prob.model
    runs = [m.first_stage_flight.aero, m.first_stage_flight.first_stage_trajectory, m.upper_stage_trajectory]
    labels = DISCIPLINES[1:]
    return MissionHistories(*(comp.last_run if m.ran(label) else None for comp, label in zip(runs, labels)))
