"""OpenMDAO wrapper of the first-stage trajectory (thesis section 3.1).

Inputs carry units; the aero table enters as two (nM, nA) arrays on grids given as
options. The simulation is event-driven (segment switches at located events), so its
outputs are piecewise smooth in the inputs; partials are forward finite differences
with a *relative* step of 1e-4 (``FD_STEP``): large enough that the change in an event
time dominates the integrator error (rtol 1e-7, i.e. ~1e-7 relative noise in the
outputs, giving ~1e-3 relative derivative noise), small enough to stay on one side of
a segment-structure change (e.g. a re-entry phase appearing or vanishing) for most
points. ``returns_to_runway`` is a 0/1 flag without a derivative; use
``downrange_at_landing`` as the constraint.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import openmdao.api as om

from ..aero.table import AeroTable
from ..case import Trajectory
from ..trajectory.first_stage import FirstStageInputs, simulate_first_stage
from ..trajectory.states import StageThrust

FD_STEP = 1e-4  # relative forward-difference step (see module docstring)

# (output name, key of the ``return`` object or budget, units, ref)
_RETURN = (
    ("reentry_downrange", "reentry_downrange_km", "km", 100.0),
    ("peak_heat_flux", "peak_heat_flux_kW_m2", "kW/m**2", 100.0),
    ("altitude_after_reentry", "altitude_after_reentry_km", "km", 10.0),
    ("max_dynamic_pressure", "max_dynamic_pressure_kPa", "kPa", 10.0),
    ("max_load_factor", "max_load_factor", None, 1.0),
    ("min_reentry_altitude", "min_reentry_altitude_km", "km", 10.0),
    ("reentry_floor_margin", "reentry_floor_margin_km", "km", 10.0),
    ("glide_start_downrange", "glide_start_downrange_km", "km", 100.0),
    ("effective_gliding_range", "effective_gliding_range_km", "km", 100.0),
    ("downrange_at_landing", "downrange_at_landing_km", "km", 100.0),
    ("returns_to_runway", "returns_to_runway", None, 1.0),
    ("landing_ground_run", "landing_ground_run_m", "m", 100.0),
    ("takeoff_ground_run", "takeoff_ground_run_m", "m", 100.0),
)
_BUDGET = ("flight_velocity", "gravity_loss", "aerodynamic_loss", "pressure_loss",
           "steering_loss", "total")


class FirstStageTrajectoryComp(om.ExplicitComponent):
    """First-stage flight from brake release to standstill; see
    :func:`tsto_mdo.trajectory.first_stage.simulate_first_stage`."""

    def initialize(self):
        self.options.declare("mach_grid", types=np.ndarray, desc="aero table Mach grid (nM,)")
        self.options.declare("alpha_grid_deg", types=np.ndarray, desc="aero table alpha grid (nA,)")
        self.options.declare("settings", types=Trajectory, default=Trajectory(),
                             desc="trajectory settings of the case (tsto_mdo.case.Trajectory)")
        self.options.declare("launch_elevation", types=float, default=0.0, desc="runway altitude [m]")
        self.last_result = None

    def setup(self):
        nm, na = self.options["mach_grid"].size, self.options["alpha_grid_deg"].size
        st = self.options["settings"]
        self.add_input("dry_mass", 7000.0, units="kg", desc="first-stage dry mass")
        self.add_input("propellant_mass", 30000.0, units="kg", desc="first-stage propellant")
        self.add_input("upper_stage_mass", 6500.0, units="kg", desc="upper-stage total mass")
        self.add_input("thrust_vac", 5.3e5, units="N", desc="all engines, incl. zeta_F")
        self.add_input("mass_flow", 180.0, units="kg/s", desc="all engines")
        self.add_input("exit_area", 0.6, units="m**2", desc="all engines")
        self.add_input("quality_factor", 0.93, desc="zeta_F")
        self.add_input("s_ref", 40.7, units="m**2", desc="aero reference area")
        self.add_input("nose_radius", 0.04, units="m", desc="wing LE radius (Eq. 3.8)")
        self.add_input("cl", np.zeros((nm, na)), desc="CL(Mach, alpha)")
        self.add_input("cd", np.full((nm, na), 0.05), desc="CD(Mach, alpha)")
        self.add_input("staging_flight_path_angle", st.staging_flight_path_angle_deg, units="deg")
        self.add_input("boostback_reserve_fraction", st.boostback.reserve_fraction)
        self.add_input("ascent_pullup_delay", st.ascent.pullup_delay_s, units="s")
        self.add_input("ascent_pullup_extra_aoa", st.ascent.pullup_extra_aoa_deg, units="deg")
        self.add_output("staging_time", 160.0, units="s")
        self.add_output("staging_altitude", 1e5, units="m", ref=1e5)
        self.add_output("staging_velocity", 1800.0, units="m/s", ref=1e3)
        self.add_output("staging_flight_path_angle_out", 1.3, units="rad")
        self.add_output("staging_downrange", 3e4, units="m", ref=1e4)
        for name in _BUDGET:
            self.add_output(f"delta_v_{name}", 100.0, units="m/s", ref=1e3)
        for name, _key, units, ref in _RETURN:
            self.add_output(name, 0.0, units=units, ref=ref)
        self.declare_partials("*", "*", method="fd", step=FD_STEP, step_calc="rel_avg", form="forward")

    def compute(self, inputs, outputs):
        o = self.options
        st = dataclasses.replace(
            o["settings"],
            staging_flight_path_angle_deg=float(inputs["staging_flight_path_angle"][0]),
            boostback=dataclasses.replace(o["settings"].boostback,
                                          reserve_fraction=float(inputs["boostback_reserve_fraction"][0])),
            ascent=dataclasses.replace(o["settings"].ascent,
                                       pullup_delay_s=float(inputs["ascent_pullup_delay"][0]),
                                       pullup_extra_aoa_deg=float(inputs["ascent_pullup_extra_aoa"][0])))
        table = AeroTable(mach=o["mach_grid"], alpha_deg=o["alpha_grid_deg"],
                          cl=np.array(inputs["cl"]), cd=np.array(inputs["cd"]),
                          s_ref=float(inputs["s_ref"][0]))
        thrust = StageThrust(thrust_vac=float(inputs["thrust_vac"][0]),
                             mass_flow=float(inputs["mass_flow"][0]),
                             exit_area=float(inputs["exit_area"][0]),
                             quality_factor=float(inputs["quality_factor"][0]))
        try:
            inp = FirstStageInputs(dry_mass=float(inputs["dry_mass"][0]),
                                   propellant_mass=float(inputs["propellant_mass"][0]),
                                   upper_stage_mass=float(inputs["upper_stage_mass"][0]),
                                   thrust=thrust, aero=table,
                                   nose_radius=float(inputs["nose_radius"][0]),
                                   launch_elevation=o["launch_elevation"], settings=st)
        except ValueError as exc:
            raise om.AnalysisError(f"first-stage trajectory: bad input ({exc})") from None
        res = simulate_first_stage(inp)
        if not self.under_approx:
            self.last_result = res
        s = res.staging
        outputs["staging_time"] = s.time
        outputs["staging_altitude"] = s.altitude
        outputs["staging_velocity"] = s.velocity
        outputs["staging_flight_path_angle_out"] = s.flight_path_angle
        outputs["staging_downrange"] = s.downrange
        for name in _BUDGET:
            outputs[f"delta_v_{name}"] = getattr(res.delta_v, name)
        for name, key, _u, _r in _RETURN:
            outputs[name] = float(res.ret[key])
