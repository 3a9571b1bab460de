"""OpenMDAO wrapper of the first-stage trajectory (thesis section 3.1).

Inputs carry units; the aero table enters as two (nM, nA) arrays on grids given as
options. The simulation is event-driven (segment switches at located events), so its
outputs are piecewise smooth in the inputs; partials are forward finite differences
with a *relative* step of 1e-4 (``FD_STEP``): large enough that the change in an event
time dominates the integrator error (rtol 1e-9 by default: the noise of the downrange at
landing is ~0.02 m and of the staging speed ~0.1 mm/s, so the forward difference of the
staging speed against the staging angle is within ~1 %, of the downrange within ~0.1 %;
see ``case.Trajectory.rtol``), small enough to stay on one side of a segment-structure
change (e.g. a re-entry phase appearing or vanishing) for most points.
``returns_to_runway`` is a 0/1 flag without a derivative; use ``downrange_at_landing``
as the constraint.

Configuration enters as declared options and inputs only (visible in the N2). The four
``[trajectory]`` keys a designer sweeps (``SWEPT``) are inputs named by their case key;
every other key of the schema (tsto_mdo.case.Trajectory and its sub-tables) is an option
(``TRAJECTORY_SETTINGS``) named by its path under ``[trajectory]`` with the sub-table's dot
written ``_`` (``trajectory.reentry.max_aoa_deg`` -> option ``reentry_max_aoa_deg``), with the
schema's default, type and range. ``compute`` reassembles the ``Trajectory`` value object
from both. The other keys are not made inputs: each input adds one flight to every
linearisation of the finite-difference block it sits in (tsto_mdo.groups.mission).
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np
import openmdao.api as om

from .. import names, registry
from ..aero.table import AeroTable
from ..aero.tables import alpha_grid, mach_grids
from ..case import CaseConfig, Trajectory, type_hints
from ..trajectory.first_stage import FirstStageInputs, simulate_first_stage
from ..trajectory.states import StageThrust
from .case_io import add_case_input, schema_options

FD_STEP = 1e-4  # relative forward-difference step (see module docstring)

_OUTPUTS = tuple(registry.lookup(k) for k in registry.summary_keys("first_stage_trajectory"))
# outputs: summary keys (docs/summary_json.md) of the ``return`` object -> ref (the registry's);
# names and units follow from the key (tsto_mdo.names)
_RETURN = {q.key.split(".", 1)[1]: q.ref for q in _OUTPUTS if q.key.startswith("return.")}
# the ascent's delta-V budget (Eq. 3.15-3.19): the summary's first_stage.delta_v_m_s keys -> ref
_BUDGET = {q.key.rsplit(".", 1)[1]: q.ref for q in _OUTPUTS if q.key.startswith("first_stage.delta_v_m_s.")}
# the staging state: summary key of ``staging`` -> (attribute of the result, its SI units,
# starting value, ref in those units: the registry's); the summary reads it in the key's units
_SI = {"s": "s", "km": "m", "m/s": "m/s", "deg": "rad"}  # the flight's units of the key's
_STAGING_START = {"time": 160.0, "altitude": 1e5, "velocity": 1800.0, "flight_path_angle": 1.3, "downrange": 3e4}


def _staging_output(q: registry.Quantity) -> tuple[str, str, float, float]:
    attr, si = q.variable.split(":")[-1], _SI[q.units]
    return attr, si, _STAGING_START[attr], om.convert_units(q.ref, q.units, si)


_STAGING = {q.key.split(".", 1)[1]: _staging_output(q) for q in _OUTPUTS if q.key.startswith("staging.")}

# the [trajectory] keys (paths under it) that are inputs: the ones a designer sweeps or optimises
SWEPT = ("staging_flight_path_angle_deg", "boostback.reserve_fraction", "ascent.pullup_delay_s",
         "ascent.pullup_extra_aoa_deg")


TRAJECTORY_SETTINGS = schema_options(Trajectory(), "trajectory", skip=SWEPT)


@functools.cache
def _fields(cls: type) -> tuple[tuple[str, type | None], ...]:
    """(field name, its section class or None for a leaf) of a schema dataclass; cached: the
    type hints are evaluated from strings, ~9/10 of an uncached assembly's time."""
    hints = type_hints(cls)
    return tuple((f.name, hints[f.name] if isinstance(hints[f.name], type) and dataclasses.is_dataclass(
        hints[f.name]) else None) for f in dataclasses.fields(cls))


def _assemble(cls: type, values: dict, prefix: str = ""):
    """The schema dataclass ``cls`` (a section, its sub-tables nested) from its leaf values by
    key path (``{"reentry.max_aoa_deg": 40.0, ...}``)."""
    return cls(**{name: _assemble(sub, values, f"{prefix}{name}.") if sub else values[prefix + name]
                  for name, sub in _fields(cls)})


def trajectory_options(settings: Trajectory) -> dict:
    """The component's options of a ``Trajectory`` section (all its keys but ``SWEPT``)."""
    return {name: names.case_value(settings, path) for name, path, _kw in TRAJECTORY_SETTINGS}


class FirstStageTrajectoryComp(om.ExplicitComponent):
    """First-stage flight from brake release to standstill; see
    :func:`tsto_mdo.trajectory.first_stage.simulate_first_stage`.

    Inputs are named as the vehicle model's outputs and the case's keys, outputs as the
    summary keys ``staging.*``, ``first_stage.delta_v_m_s.*``, ``return.*``. Options: the aero
    table's grids, the runway altitude and the trajectory settings (``TRAJECTORY_SETTINGS``);
    :meth:`case_options` gives them from a case.
    """

    def initialize(self):
        self.options.declare("mach_grid", types=np.ndarray, desc="aero table Mach grid (nM,)")
        self.options.declare("alpha_grid_deg", types=np.ndarray, desc="aero table alpha grid (nA,)")
        self.options.declare("launch_elevation", types=float, default=0.0,
                             desc="runway altitude [m] (mission.launch_site.elevation_m)")
        for name, _path, kw in TRAJECTORY_SETTINGS:
            self.options.declare(name, **kw)
        self.last_run = None

    @staticmethod
    def case_options(config: CaseConfig) -> dict:
        """The options of a case (the mission group builds the component with them); the
        grids are those of the case's aero table (tsto_mdo.aero.tables, as Aerodynamics)."""
        m_sub, m_sup = mach_grids(config.aero)
        return {"mach_grid": np.concatenate([m_sub, m_sup]), "alpha_grid_deg": alpha_grid(config.aero),
                "launch_elevation": float(config.mission.launch_site.elevation_m),
                **trajectory_options(config.trajectory)}

    def trajectory_settings(self, inputs) -> Trajectory:
        """The flight's ``Trajectory``: the options, and the inputs of the ``SWEPT`` keys."""
        values = {path: self.options[name] for name, path, _kw in TRAJECTORY_SETTINGS}
        values.update({path: float(inputs[names.variable("trajectory." + path)][0]) for path in SWEPT})
        return _assemble(Trajectory, values)

    def setup(self):
        nm, na = self.options["mach_grid"].size, self.options["alpha_grid_deg"].size
        default = Trajectory()  # the schema's; the groups set the case's (case_io)
        self.add_input("first_stage:dry_mass", 7000.0, units="kg")
        add_case_input(self, "first_stage.propellant_mass_kg", 30000.0)
        self.add_input("upper_stage:total_mass", 6500.0, units="kg")
        self.add_input("first_stage:thrust_vac", 5.3e5, units="N", desc="all engines, incl. zeta_F")
        self.add_input("first_stage:mass_flow", 180.0, units="kg/s", desc="all engines")
        self.add_input("first_stage:exit_area", 0.6, units="m**2", desc="all engines")
        self.add_input("first_stage:quality_factor", 0.93, desc="zeta_F")
        self.add_input("aero:reference_area", 40.7, units="m**2", desc="aero reference area")
        self.add_input("first_stage:wing:le_radius", 0.04, units="m", desc="nose radius of Eq. 3.8")
        self.add_input("aero:CL", np.zeros((nm, na)), desc="CL(Mach, alpha)")
        self.add_input("aero:CD", np.full((nm, na), 0.05), desc="CD(Mach, alpha)")
        self.add_input("aero:CD_plume_relief", np.zeros(nm),
                       desc="base drag the plume takes away while the engines run, per Mach")
        for path in SWEPT:
            add_case_input(self, "trajectory." + path, names.case_value(default, path))
        add_case_input(self, "uncertainty.atmospheric_density", 1.0)
        for key, (_attr, units, val, ref) in _STAGING.items():
            self.add_output(names.variable("staging." + key), val, units=units, ref=ref)
        for name, ref in _BUDGET.items():
            self.add_output(f"first_stage:delta_v:{name}", 100.0, units="m/s", ref=ref)
        for key, ref in _RETURN.items():
            self.add_output(names.variable("return." + key), 0.0, units=names.units("return." + key), ref=ref)
        self.declare_partials("*", "*", method="fd", step=FD_STEP, step_calc="rel_avg", form="forward")

    def compute(self, inputs, outputs):
        o = self.options
        x = lambda name: float(inputs[name][0])  # noqa: E731
        st = self.trajectory_settings(inputs)
        table = AeroTable(mach=o["mach_grid"], alpha_deg=o["alpha_grid_deg"],
                          cl=np.array(inputs["aero:CL"]), cd=np.array(inputs["aero:CD"]),
                          s_ref=x("aero:reference_area"),
                          extra={"cd_plume_relief": np.array(inputs["aero:CD_plume_relief"])})
        thrust = StageThrust(thrust_vac=x("first_stage:thrust_vac"), mass_flow=x("first_stage:mass_flow"),
                             exit_area=x("first_stage:exit_area"), quality_factor=x("first_stage:quality_factor"))
        try:
            inp = FirstStageInputs(dry_mass=x("first_stage:dry_mass"),
                                   propellant_mass=x("first_stage:propellant_mass"),
                                   upper_stage_mass=x("upper_stage:total_mass"), thrust=thrust, aero=table,
                                   nose_radius=x("first_stage:wing:le_radius"),
                                   launch_elevation=o["launch_elevation"], settings=st,
                                   density_factor=x("uncertainty:atmospheric_density"))
        except ValueError as exc:
            raise om.AnalysisError(f"first-stage trajectory: bad input ({exc})") from None
        res = simulate_first_stage(inp)
        if not self.under_approx:
            self.last_run = res
        for key, (attr, *_rest) in _STAGING.items():
            outputs[names.variable("staging." + key)] = getattr(res.staging, attr)
        for name in _BUDGET:
            outputs[f"first_stage:delta_v:{name}"] = getattr(res.delta_v, name)
        for key in _RETURN:
            outputs[names.variable("return." + key)] = float(res.ret[key])
