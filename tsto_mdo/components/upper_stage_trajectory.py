"""OpenMDAO wrapper of the upper-stage trajectory (thesis section 3.2).

A thin :class:`om.ExplicitComponent` over
:func:`tsto_mdo.trajectory.upper_stage.simulate_upper_stage`; the last result (with its
time history) is kept as ``self.result`` for reporting.

Partials: the trajectory is an event-driven black box, so finite differences, central,
with an absolute step per input sized for it. The integration runs at rtol 1e-10, so
the outputs carry ~1e-9 relative noise (propellant remaining ~1e-5 kg); located event
times move smoothly with the inputs. The steps below are ~1e-5 of each input's scale:
large against that noise (noise/step ~1e-4 of the derivative) and small enough that the
central-difference truncation error is below 1e-4 (checked against wide differences in
tests/test_upper_stage.py). ``reached`` is a flag (0/1) and gets no partials; use
``propellant_remaining >= 0`` as the smooth constraint.

Guidance ``"optimal"`` solves the steering inside every compute
(:mod:`tsto_mdo.trajectory.upper_stage_guidance`), warm-started: a full evaluation starts
from the last full evaluation's solution; the finite-difference evaluations around it all
start from that same base solution, so each partial sees one deterministic function of
the inputs (the inner solve converges to ~1e-8 kg, far below the ~1e-3 kg changes the
steps below produce).
"""
from __future__ import annotations

import math

import openmdao.api as om

from ..trajectory.states import StageThrust, StagingState
from ..trajectory.upper_stage import GUIDANCE_MODES, UpperStageInputs, simulate_upper_stage

# input name -> (units, default, FD step in those units)
_SCALARS = {
    "staging_time": ("s", 170.0, None),  # only offsets the history: no partials
    "staging_altitude": ("m", 80e3, 1.0),
    "staging_velocity": ("m/s", 1768.3, 0.01),
    "staging_flight_path_angle": ("rad", math.radians(79.0), 1e-5),
    "staging_downrange": ("m", 25e3, 10.0),
    "dry_mass": ("kg", 308.0, 0.01),
    "propellant_mass": ("kg", 6000.0, 0.05),
    "payload_mass": ("kg", 250.0, 0.01),
    "thrust_vac": ("N", 39.8e3, 0.5),
    "mass_flow": ("kg/s", 12.0, 1e-4),
    "latitude": ("rad", math.radians(44.0), 1e-5),
    "orbit_altitude": ("m", 600e3, 5.0),
    "orbit_inclination": ("rad", math.radians(97.8), 1e-5),
}
_ARRAYS = {"steering_aoa": ("rad", 1e-5), "steering_duration": ("s", 1e-3),
           "steering_end_gamma": ("rad", 1e-5)}
_FD_OUTPUTS = ["propellant_remaining", "apogee_altitude", "perigee_altitude", "delta_v_flight",
               "gravity_loss", "steering_loss", "delta_v_total", "min_altitude",
               "cutoff_flight_path_angle", "coast_floor_margin"]


class UpperStageTrajectory(om.ExplicitComponent):
    """Upper-stage flight from the staging state to the target circular orbit (section 3.2)."""

    def initialize(self):
        self.options.declare("n_steps", types=int, default=0, desc="number of steering steps")
        self.options.declare("end_on_gamma", types=tuple, default=(),
                             desc="per step: True if it also ends at steering_end_gamma (empty = none)")
        self.options.declare("northbound", types=bool, default=True, desc="Eq. 3.23 solution")
        self.options.declare("coast_floor_altitude", types=float, default=80e3,
                             desc="minimum coast altitude [m]; below it the analysis fails")
        self.options.declare("exit_area", types=float, default=0.0,
                             desc="nozzle exit area [m^2] (unused in vacuum; kept in StageThrust)")
        self.options.declare("guidance", default="steps", values=GUIDANCE_MODES,
                             desc="burn-1 steering: the steps, the solved linear-tangent law, or Dymos")
        self.result = None
        self._warm = None  # guidance "optimal": solution of the last full evaluation

    def setup(self):
        n = self.options["n_steps"]
        if len(self.options["end_on_gamma"]) not in (0, n):
            raise ValueError(f"{self.msginfo}: end_on_gamma has {len(self.options['end_on_gamma'])} "
                             f"entries for {n} steering steps (give one per step, or none)")
        for name, (units, default, _) in _SCALARS.items():
            self.add_input(name, default, units=units)
        # at least one entry so the variables exist; only the first n_steps are flown
        self.add_input("steering_aoa", 0.0, units="rad", shape=max(n, 1),
                       desc="angle of attack of each steering step")
        self.add_input("steering_duration", 0.0, units="s", shape=max(n, 1),
                       desc="duration of each steering step, flown from staging")
        self.add_input("steering_end_gamma", 0.0, units="rad", shape=max(n, 1),
                       desc="flight-path angle ending a step early (steps flagged in end_on_gamma)")
        self.add_output("propellant_remaining", 0.0, units="kg",
                        desc="propellant left in orbit; negative = deficit (virtual propellant)")
        self.add_output("propellant_mass_fraction", 0.9, units=None,
                        desc="propellant / (propellant + dry + payload)")
        self.add_output("apogee_altitude", 600e3, units="m", desc="orbit achieved")
        self.add_output("perigee_altitude", 600e3, units="m", desc="orbit achieved")
        self.add_output("inclination", 1.7, units="rad")
        self.add_output("reached", 0.0, units=None, desc="1.0 if the orbit is reached, else 0.0")
        self.add_output("delta_v_flight", 0.0, units="m/s", desc="inertial speed gain")
        self.add_output("gravity_loss", 0.0, units="m/s")
        self.add_output("steering_loss", 0.0, units="m/s")
        self.add_output("delta_v_total", 0.0, units="m/s", desc="Tsiolkovsky, Eq. 3.15")
        self.add_output("min_altitude", 100e3, units="m", ref=1e5,
                        desc="lowest altitude of the coast to apogee (below the coast floor the analysis fails)")
        self.add_output("cutoff_flight_path_angle", 0.1, units="rad",
                        desc="flight-path angle at the end of burn 1; >= 0 keeps the coast above the floor")
        self.add_output("coast_floor_margin", 20e3, units="m", ref=1e4,
                        desc="lowest coast altitude minus the coast floor; < 0 only in guidance 'optimal' "
                             "when no steering keeps the coast above the floor")

    def setup_partials(self):
        for name, (_, _, step) in _SCALARS.items():
            if step is not None:
                self.declare_partials(_FD_OUTPUTS, name, method="fd", form="central", step=step,
                                      step_calc="abs")
        for name, (_, step) in _ARRAYS.items():
            if self.options["n_steps"] == 0:
                break  # no steps flown (e.g. guidance "optimal"): no dependence
            if name == "steering_end_gamma" and not any(self.options["end_on_gamma"]):
                continue  # not flown: no dependence
            self.declare_partials(_FD_OUTPUTS, name, method="fd", form="central", step=step,
                                  step_calc="abs")
        self.declare_partials("propellant_mass_fraction", ["dry_mass", "propellant_mass", "payload_mass"])

    def _upper_stage_inputs(self, inputs) -> UpperStageInputs:
        n = self.options["n_steps"]
        f = lambda k: float(inputs[k][0])  # noqa: E731
        staging = StagingState(time=f("staging_time"), altitude=f("staging_altitude"),
                               velocity=f("staging_velocity"),
                               flight_path_angle=f("staging_flight_path_angle"),
                               downrange=f("staging_downrange"))
        thrust = StageThrust(thrust_vac=f("thrust_vac"), mass_flow=f("mass_flow"),
                             exit_area=self.options["exit_area"], quality_factor=1.0)
        try:
            return UpperStageInputs(
                dry_mass=f("dry_mass"), propellant_mass=f("propellant_mass"),
                payload_mass=f("payload_mass"), thrust=thrust, staging=staging,
                orbit_altitude=f("orbit_altitude"), orbit_inclination=f("orbit_inclination"),
                launch_latitude=f("latitude"),
                steering_aoa=tuple(float(a) for a in inputs["steering_aoa"][:n]),
                steering_duration=tuple(float(d) for d in inputs["steering_duration"][:n]),
                steering_end_gamma=self._end_gamma(inputs),
                northbound=self.options["northbound"],
                coast_floor_altitude=self.options["coast_floor_altitude"],
                guidance=self.options["guidance"])
        except ValueError as exc:
            raise om.AnalysisError(f"upper stage: {exc}") from None

    def _end_gamma(self, inputs) -> tuple[float, ...]:
        n, flags = self.options["n_steps"], self.options["end_on_gamma"]
        if not any(flags):
            return ()
        return tuple(float(g) if on else math.nan
                     for g, on in zip(inputs["steering_end_gamma"][:n], flags))

    def compute(self, inputs, outputs):
        res = simulate_upper_stage(self._upper_stage_inputs(inputs), keep_history=not self.under_approx,
                                   warm_start=self._warm)
        if not self.under_approx:
            self.result = res
            self._warm = res.guidance_warm_start  # None for steps and dymos
        b = res.budget
        outputs["propellant_remaining"] = res.propellant_remaining
        outputs["propellant_mass_fraction"] = res.propellant_mass_fraction
        outputs["apogee_altitude"] = res.apogee_altitude
        outputs["perigee_altitude"] = res.perigee_altitude
        outputs["inclination"] = res.inclination
        outputs["reached"] = 1.0 if res.reached else 0.0
        outputs["delta_v_flight"] = b.flight_velocity
        outputs["gravity_loss"] = b.gravity_loss
        outputs["steering_loss"] = b.steering_loss
        outputs["delta_v_total"] = b.total
        outputs["min_altitude"] = res.min_altitude
        outputs["cutoff_flight_path_angle"] = res.cutoff_flight_path_angle
        outputs["coast_floor_margin"] = res.coast_floor_margin

    def compute_partials(self, inputs, partials):
        md, mp, ml = (float(inputs[k][0]) for k in ("dry_mass", "propellant_mass", "payload_mass"))
        m0 = md + mp + ml
        partials["propellant_mass_fraction", "propellant_mass"] = (md + ml) / m0 ** 2
        partials["propellant_mass_fraction", "dry_mass"] = -mp / m0 ** 2
        partials["propellant_mass_fraction", "payload_mass"] = -mp / m0 ** 2
