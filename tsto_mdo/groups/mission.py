"""The whole mission as one OpenMDAO model: vehicle -> aerodynamics -> first stage -> upper stage.

::

    Mission
      vehicle            Vehicle group (propulsion, planform, geometry, mass loop + solver)
      first_stage_flight group, FD semi-totals (see below)
        aero             Aerodynamics: CL/CD(Mach, alpha) tables from the geometry
        first_stage_trajectory
      upper_stage_trajectory
      size_to_orbit      BalanceComp (optional): upper-stage propellant so that 0 kg is left

Objective and constraints are outputs of these (``OBJECTIVES``, ``CONSTRAINTS``): the
upper-stage propellant fraction; downrange at landing, propellant remaining and the
optional ``[limits]`` (heat flux, q, load factor, runway), used by the optimizer and the
pass/fail table of ``tsto run``.

Promoted variable names follow the Vehicle group (``first_stage:dry_mass``, ``wing:panels:span``
...); trajectory settings that are design variables are ``trajectory:*``.

Derivatives. The trajectories are event-driven simulations (finite differences), and the
first-stage one depends on the ~3500 cells of the aero tables. Differencing it cell by
cell would cost thousands of simulations, so ``first_stage_flight`` (aero + first-stage
trajectory) is differenced as one block with respect to its ~25 geometric and mass inputs
(``approx_totals``): each column is one table build (cached while the geometry is
unchanged) plus one simulation. The optimizer differences the whole model per design
variable (see :mod:`tsto_mdo.drivers.optimize`).
"""
from __future__ import annotations

import importlib.util
import re
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import openmdao.api as om

from ..aero.tables import alpha_grid, mach_grids
from ..case import CaseConfig, CaseError
from ..components.aero import AERO_INPUT_PROMOTES, AERO_OUTPUT_PROMOTES, Aerodynamics
from ..components.errors import raise_as_discipline
from ..components.first_stage_trajectory import FirstStageTrajectoryComp
from ..components.upper_stage_trajectory import UpperStageTrajectory
from ..trajectory.upper_stage import steering_end_gamma, target_inclination
from .vehicle import Vehicle, aero_only_input_defaults, require_aero_backend, vehicle_input_defaults

# Model outputs the case may constrain: name -> (promoted path, units)
CONSTRAINTS = {
    "downrange_at_landing_km": ("first_stage:downrange_at_landing", "km"),
    "propellant_remaining_kg": ("upper_stage:propellant_remaining", "kg"),
    "peak_heat_flux_kW_m2": ("first_stage:peak_heat_flux", "kW/m**2"),
    "max_dynamic_pressure_kPa": ("first_stage:max_dynamic_pressure", "kPa"),
    "max_load_factor": ("first_stage:max_load_factor", None),
    "reentry_floor_margin_km": ("first_stage:reentry_floor_margin", "km"),
    "landing_ground_run_m": ("first_stage:landing_ground_run", "m"),
    "takeoff_ground_run_m": ("first_stage:takeoff_ground_run", "m"),
    "effective_gliding_range_km": ("first_stage:effective_gliding_range", "km"),
    "staging_altitude_km": ("first_stage:staging_altitude", "km"),
    "upper_stage_min_altitude_km": ("upper_stage:min_altitude", "km"),
    "upper_stage_cutoff_flight_path_angle_deg": ("upper_stage:cutoff_flight_path_angle", "deg"),
    # lowest coast altitude above upper_stage.coast_floor_altitude_km (< 0 only in guidance
    # "optimal", when no steering of the law keeps the coast above the floor)
    "upper_stage_coast_floor_margin_km": ("upper_stage:coast_floor_margin", "km"),
    "first_stage_total_mass_kg": ("first_stage:total_mass", "kg"),
    "upper_stage_propellant_mass_fraction": ("upper_stage:propellant_mass_fraction", None),
}
OBJECTIVES = {
    "upper_stage.propellant_mass_fraction": ("upper_stage:propellant_mass_fraction", None),
    "first_stage.total_mass_kg": ("first_stage:total_mass", "kg"),
    "upper_stage.propellant_mass_kg": ("upper_stage:propellant_mass", "kg"),
}
# Design variables: case name pattern -> (promoted input, units, case-file key); [i] = index
DESIGN_VARIABLES = {
    r"staging_flight_path_angle_deg": ("trajectory:staging_flight_path_angle", "deg",
                                       "trajectory.staging_flight_path_angle_deg"),
    r"first_stage\.propellant_mass_kg": ("first_stage:propellant_mass", "kg", "first_stage.propellant_mass_kg"),
    r"upper_stage\.propellant_mass_kg": ("upper_stage:propellant_mass", "kg", "upper_stage.propellant_mass_kg"),
    r"upper_stage\.steering\[(\d+)\]\.aoa_deg": ("upper_stage:steering_aoa", "deg",
                                                "upper_stage.steering[{i}].aoa_deg"),
    r"upper_stage\.steering\[(\d+)\]\.duration_s": ("upper_stage:steering_duration", "s",
                                                     "upper_stage.steering[{i}].duration_s"),
    # only for steps whose case file gives an end_flight_path_angle_deg (checked at set-up)
    r"upper_stage\.steering\[(\d+)\]\.end_flight_path_angle_deg": (
        "upper_stage:steering_end_gamma", "deg", "upper_stage.steering[{i}].end_flight_path_angle_deg"),
    r"wing\.panels\[(\d+)\]\.span_m": ("wing:panels:span", "m", "first_stage.wing.panels[{i}].span_m"),
    r"wing\.panels\[(\d+)\]\.root_chord_m": ("wing:panels:root_chord", "m",
                                              "first_stage.wing.panels[{i}].root_chord_m"),
    r"wing\.panels\[(\d+)\]\.tip_chord_m": ("wing:panels:tip_chord", "m",
                                             "first_stage.wing.panels[{i}].tip_chord_m"),
    r"wing\.panels\[(\d+)\]\.le_sweep_deg": ("wing:panels:le_sweep", "deg",
                                              "first_stage.wing.panels[{i}].le_sweep_deg"),
    r"boostback_reserve_fraction": ("trajectory:boostback_reserve_fraction", None,
                                    "trajectory.boostback.reserve_fraction"),
    r"trajectory\.ascent\.pullup_delay_s": ("trajectory:ascent_pullup_delay", "s",
                                                "trajectory.ascent.pullup_delay_s"),
    r"trajectory\.ascent\.pullup_extra_aoa_deg": ("trajectory:ascent_pullup_extra_aoa", "deg",
                                                   "trajectory.ascent.pullup_extra_aoa_deg"),
}
# Optional limits of the case's [limits] table -> (constraint name, config attribute)
LIMITS = (("peak_heat_flux_kW_m2", "max_heat_flux_kW_m2"),
          ("max_dynamic_pressure_kPa", "max_dynamic_pressure_kPa"),
          ("max_load_factor", "max_load_factor"),
          ("landing_ground_run_m", "runway_length_m"))


def resolve_design_variable(name: str) -> tuple[str, str | None, int | None, str]:
    """Case design-variable name -> (promoted input, units, index or None, case-file key)."""
    for pattern, (path, units, key) in DESIGN_VARIABLES.items():
        m = re.fullmatch(pattern, name)
        if m:
            index = int(m.group(1)) if m.groups() else None
            return path, units, index, key.format(i=index)
    allowed = ", ".join(p.replace(r"(\d+)", "i").replace("\\", "") for p in DESIGN_VARIABLES)
    raise CaseError(f"optimize.design_variables: unknown name '{name}'; allowed: {allowed}")


# First-stage trajectory inputs -> promoted names of the vehicle model
_FS_TRAJ_INPUTS = [
    ("dry_mass", "first_stage:dry_mass"), ("propellant_mass", "first_stage:propellant_mass"),
    ("upper_stage_mass", "upper_stage:total_mass"), ("thrust_vac", "first_stage:thrust_vac"),
    ("mass_flow", "first_stage:mass_flow"), ("exit_area", "first_stage:exit_area"),
    ("quality_factor", "first_stage:quality_factor"), ("nose_radius", "wing:le_radius"),
    ("staging_flight_path_angle", "trajectory:staging_flight_path_angle"),
    ("boostback_reserve_fraction", "trajectory:boostback_reserve_fraction"),
    ("ascent_pullup_delay", "trajectory:ascent_pullup_delay"),
    ("ascent_pullup_extra_aoa", "trajectory:ascent_pullup_extra_aoa"),
]
_FS_TRAJ_OUTPUTS = ["staging_time", "staging_altitude", "staging_velocity", "staging_downrange",
                    "reentry_downrange", "peak_heat_flux", "altitude_after_reentry",
                    "min_reentry_altitude", "reentry_floor_margin",
                    "max_dynamic_pressure", "max_load_factor", "glide_start_downrange",
                    "effective_gliding_range", "downrange_at_landing", "returns_to_runway",
                    "landing_ground_run", "takeoff_ground_run",
                    "delta_v_flight_velocity", "delta_v_gravity_loss", "delta_v_aerodynamic_loss",
                    "delta_v_pressure_loss", "delta_v_steering_loss", "delta_v_total"]
_US_TRAJ_INPUTS = [
    ("staging_time", "first_stage:staging_time"), ("staging_altitude", "first_stage:staging_altitude"),
    ("staging_velocity", "first_stage:staging_velocity"),
    ("staging_flight_path_angle", "first_stage:staging_flight_path_angle_out"),
    ("staging_downrange", "first_stage:staging_downrange"),
    ("dry_mass", "upper_stage:dry_mass"), ("propellant_mass", "upper_stage:propellant_mass"),
    ("payload_mass", "payload_mass"), ("thrust_vac", "upper_stage:thrust_vac"),
    ("mass_flow", "upper_stage:mass_flow"), ("latitude", "mission:launch_latitude"),
    ("orbit_altitude", "mission:orbit_altitude"), ("orbit_inclination", "mission:orbit_inclination"),
    ("steering_aoa", "upper_stage:steering_aoa"), ("steering_duration", "upper_stage:steering_duration"),
    ("steering_end_gamma", "upper_stage:steering_end_gamma"),
]
_US_TRAJ_OUTPUTS = ["propellant_remaining", "apogee_altitude", "perigee_altitude", "inclination",
                    "reached", "delta_v_flight", "gravity_loss", "steering_loss", "delta_v_total",
                    "min_altitude", "cutoff_flight_path_angle", "coast_floor_margin"]


class Mission(om.Group):
    """Vehicle, aerodynamics and both trajectories of a case, with objective and constraints."""

    def initialize(self):
        self.options.declare("config", types=CaseConfig)
        self.timing = defaultdict(float)

    def setup(self):
        c = self.options["config"]
        require_aero_backend(c)
        m_sub, m_sup = mach_grids(c.aero)
        self.mach_grid = np.concatenate([m_sub, m_sup])
        self.alpha_grid = alpha_grid(c.aero)
        coupled_q = c.model.couple_dive_pressure

        veh = self.add_subsystem("vehicle", Vehicle(config=c), promotes=["*"])
        flight = self.add_subsystem("first_stage_flight", om.Group(), promotes=["*"])
        aero = flight.add_subsystem(
            "aero", Aerodynamics(config_aero=c.aero, uncertainty=c.uncertainty,
                                 n_panels=len(c.first_stage.wing.panels)),
            promotes_inputs=AERO_INPUT_PROMOTES, promotes_outputs=AERO_OUTPUT_PROMOTES)
        fs_out = [(n, f"first_stage:{n}") for n in _FS_TRAJ_OUTPUTS]
        fs_out.append(("staging_flight_path_angle_out", "first_stage:staging_flight_path_angle_out"))
        if coupled_q:  # second cycle: q_L of Eq. 2.30 = the trajectory's maximum q
            fs_out = [o for o in fs_out if o[0] != "max_dynamic_pressure"]
            fs_out.append(("max_dynamic_pressure", "structure:dive_dynamic_pressure"))
        fs = flight.add_subsystem(
            "first_stage_trajectory",
            FirstStageTrajectoryComp(mach_grid=self.mach_grid, alpha_grid_deg=self.alpha_grid,
                                     settings=c.trajectory,
                                     launch_elevation=float(c.mission.launch_site.elevation_m)),
            promotes_inputs=_FS_TRAJ_INPUTS, promotes_outputs=fs_out)
        flight.connect("aero:CL", "first_stage_trajectory.cl")
        flight.connect("aero:CD", "first_stage_trajectory.cd")
        flight.connect("aero:s_ref", "first_stage_trajectory.s_ref")
        flight.approx_totals(method="fd", step=1e-4, step_calc="rel_avg", form="forward")

        _check_guidance(c)
        us = self.add_subsystem(
            "upper_stage_trajectory",
            UpperStageTrajectory(n_steps=len(c.upper_stage.steering),
                                 end_on_gamma=tuple(s.end_flight_path_angle_deg != "none"
                                                    for s in c.upper_stage.steering),
                                 northbound=c.mission.launch_heading == "north",
                                 coast_floor_altitude=c.upper_stage.coast_floor_altitude_km * 1e3,
                                 guidance=c.upper_stage.guidance),
            promotes_inputs=_US_TRAJ_INPUTS,
            promotes_outputs=[(n, f"upper_stage:{n}") for n in _US_TRAJ_OUTPUTS]
            + [("propellant_mass_fraction", "upper_stage:propellant_mass_fraction_traj")])

        if c.model.size_to_orbit:
            bal = self.add_subsystem("size_to_orbit", om.BalanceComp(), promotes=["*"])
            bal.add_balance("upper_stage:propellant_mass", units="kg", lhs_name="upper_stage:propellant_remaining",
                            rhs_val=0.0, val=c.upper_stage.propellant_mass_kg, lower=1.0,
                            ref=1000.0, res_ref=10.0,
                            eq_units="kg")

        for label, comp in (("vehicle", veh), ("aero", aero), ("first_stage_trajectory", fs),
                            ("upper_stage_trajectory", us)):
            _time_compute(comp, label, self.timing)
            raise_as_discipline(comp, label)  # its failures name it (components/errors.py)

        if coupled_q or c.model.size_to_orbit:
            if c.model.size_to_orbit:
                newton = om.NewtonSolver(solve_subsystems=True, maxiter=c.model.max_iterations,
                                         rtol=c.model.rtol, atol=1e-3, iprint=2,  # progress: one line per iteration
                                         err_on_non_converge=True)
                newton.linesearch = om.BoundsEnforceLS()
                self.nonlinear_solver = newton
                self.linear_solver = om.DirectSolver()
            else:
                self.nonlinear_solver = om.NonlinearBlockGS(maxiter=c.model.max_iterations,
                                                            rtol=c.model.rtol, iprint=0,
                                                            err_on_non_converge=True)
        self._set_defaults(c)

    def _set_defaults(self, c: CaseConfig):
        d = self.set_input_defaults
        # inputs the aerodynamics shares with the vehicle model need their defaults here too
        for name, value, units in vehicle_input_defaults(c) + aero_only_input_defaults(c):
            if c.model.couple_dive_pressure and name == "structure:dive_dynamic_pressure":
                continue  # an output of the trajectory in that mode
            if c.model.size_to_orbit and name == "upper_stage:propellant_mass":
                continue  # the balance's state in that mode
            d(name, value, units=units)
        steps = c.upper_stage.steering
        n = max(len(steps), 1)
        d("upper_stage:steering_aoa", np.radians([s.aoa_deg for s in steps]) if steps else np.zeros(n),
          units="rad")
        d("upper_stage:steering_duration", np.array([s.duration_s for s in steps]) if steps else np.zeros(n),
          units="s")
        d("upper_stage:steering_end_gamma", np.nan_to_num(steering_end_gamma(steps)) if steps else np.zeros(n),
          units="rad")
        d("trajectory:staging_flight_path_angle", c.trajectory.staging_flight_path_angle_deg, units="deg")
        d("trajectory:boostback_reserve_fraction", c.trajectory.boostback.reserve_fraction)
        d("trajectory:ascent_pullup_delay", c.trajectory.ascent.pullup_delay_s, units="s")
        d("trajectory:ascent_pullup_extra_aoa", c.trajectory.ascent.pullup_extra_aoa_deg, units="deg")
        d("mission:launch_latitude", c.mission.launch_site.latitude_deg, units="deg")
        d("mission:orbit_altitude", c.mission.orbit_altitude_km, units="km")
        d("mission:orbit_inclination", np.degrees(target_inclination(c.mission)), units="deg")


def _check_guidance(c: CaseConfig):
    """Case errors of ``upper_stage.guidance`` found before anything runs."""
    g = c.upper_stage.guidance
    if g != "steps" and c.upper_stage.steering:
        raise CaseError(f"upper_stage.steering: {len(c.upper_stage.steering)} steps given, but guidance = "
                        f"\"{g}\" chooses its own steering and flies none; remove them (steering = [] "
                        "in a case that extends one with steps) or use guidance = \"steps\"")
    if g == "dymos" and importlib.util.find_spec("tsto_mdo.trajectory.upper_stage_dymos") is None:
        raise CaseError("upper_stage.guidance = \"dymos\": the Dymos reference solver "
                        "(tsto_mdo/trajectory/upper_stage_dymos.py) is not part of this installation; "
                        "use guidance = \"optimal\" or \"steps\"")


def _time_compute(comp, label: str, timing: dict):
    """Accumulate the wall time of a subsystem's evaluations under ``label``."""
    if isinstance(comp, om.Group):
        original = comp._solve_nonlinear
        attr = "_solve_nonlinear"
    else:
        original = comp.compute
        attr = "compute"

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            timing[label] += time.perf_counter() - t0

    setattr(comp, attr, timed)


def build_mission_problem(config: CaseConfig, *, recorder_path: str | Path | None = None,
                          comm=None) -> om.Problem:
    """An ``om.Problem`` with the :class:`Mission` of ``config`` as its model, set up
    (``comm``: its MPI communicator, default OpenMDAO's)."""
    prob = om.Problem(model=Mission(config=config), reports=False, **({"comm": comm} if comm else {}))
    if recorder_path is not None:
        rec = om.SqliteRecorder(str(recorder_path))
        prob.add_recorder(rec)
        prob.recording_options["includes"] = ["*"]
        prob.recording_options["record_inputs"] = True
    prob.setup(check=False)
    return prob


def mission_results(prob: om.Problem):
    """(aero table, first-stage result, upper-stage result) of the last evaluation; None if not run."""
    m = prob.model
    return (m.first_stage_flight.aero.last_table, m.first_stage_flight.first_stage_trajectory.last_result,
            m.upper_stage_trajectory.result)
