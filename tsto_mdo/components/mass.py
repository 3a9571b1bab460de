"""Stage mass components (thin wrappers over tsto_mdo.physics.mass, Eq. 2.17-2.32, Table 2.1).

``FirstStageMass`` takes the take-off mass as an input: its airframe relations
depend on it, and it contains the dry mass it produces (Fig. 2.6). ``TakeoffMass``
closes the sum; the ``Vehicle`` group converges the cycle with a nonlinear solver.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case import CaseConfig, Engine
from ..physics import mass as phys
from .case_io import add_case_input, case_choices

_TANK_INPUTS = (("fuel_volume", "m**3"), ("oxidizer_volume", "m**3"), ("fuel_tank_length", "m"),
                ("fuel_tank_diameter", "m"), ("oxidizer_tank_length", "m"), ("oxidizer_tank_diameter", "m"))


def _propulsion_kwargs(comp, inputs, st, diameter, length):
    """Keyword arguments of the shared Table 2.1 rows from a component's options and inputs."""
    o, x = comp.options, lambda name: inputs[f"{st}:{name}"][0]  # noqa: E731
    kw = {name: x(name) for name, _u in _TANK_INPUTS}
    kw.update(thrust_vac_per_engine=x("thrust_vac") / o["engine_count"], engine_count=o["engine_count"],
              chamber_pressure=x("engine:chamber_pressure"), fuel=o["fuel"], oxidizer=o["oxidizer"],
              tank_pressure=x("tanks:tank_pressure"), pressurant_gas=o["pressurant_gas"],
              pressurant_temperature=x("tanks:pressurant_temperature"),
              pressurant_pressure=x("tanks:pressurant_pressure"), diameter=diameter, length=length)
    return kw


def _declare_propulsion_options(comp, st):
    """The stage's discrete choices (tsto_mdo.case.Engine, Tanks) as options."""
    comp.options.declare("engine_count", types=int, default=1, lower=1, desc=f"{st}.engine.count")
    comp.options.declare("fuel", default="RP-1", values=case_choices(Engine, "fuel"),
                         desc=f"{st}.engine.fuel (tank and insulation rows)")
    comp.options.declare("oxidizer", default="H2O2", values=case_choices(Engine, "oxidizer"),
                         desc=f"{st}.engine.oxidizer (tank and insulation rows)")
    comp.options.declare("pressurant_gas", default="helium", values=tuple(phys.PRESSURANT_GASES),
                         desc=f"{st}.tanks.pressurant_gas (Eq. 2.22-2.23)")


def _propulsion_case_options(stage_cfg) -> dict:
    e = stage_cfg.engine
    return {"engine_count": e.count, "fuel": e.fuel, "oxidizer": e.oxidizer,
            "pressurant_gas": stage_cfg.tanks.pressurant_gas}


def _propulsion_dependencies(comp, st, diameter, length):
    """Inputs of each shared Table 2.1 row (tsto_mdo.physics.mass._propulsion_items), before
    the dry-mass factor; a row that is identically zero (no insulation) has none."""
    o = comp.options
    thrust, pc = f"{st}:thrust_vac", f"{st}:engine:chamber_pressure"
    pressurant = [f"{st}:tanks:{k}" for k in ("tank_pressure", "pressurant_temperature", "pressurant_pressure")]
    insulation = []  # Eq. 2.20: pi D L + pi D^2 of each insulated tank
    for tank, propellant in (("fuel", o["fuel"]), ("oxidizer", o["oxidizer"])):
        if phys.INSULATION_COEFFICIENTS.get(propellant, 0.0) != 0.0:
            insulation += [f"{st}:{tank}_tank_length", f"{st}:{tank}_tank_diameter"]
    return {
        "rocket_engine": [thrust],  # Eq. 2.17, per engine x count
        "thrust_structure": [thrust],  # Eq. 2.18
        "fuel_tank": [f"{st}:fuel_volume"],  # Eq. 2.19
        "oxidizer_tank": [f"{st}:oxidizer_volume"],
        "tank_thermal_protection": insulation,
        "intertank_structure": [f"{st}:fuel_tank_diameter", f"{st}:oxidizer_tank_diameter"],  # Eq. 2.21
        # Eq. 2.22-2.24: the total volume, the tank and storage pressures, the gas temperature
        "pressurant_tanks": [f"{st}:fuel_volume", f"{st}:oxidizer_volume"] + pressurant,
        "valves": [thrust, pc],  # Eq. 2.25
        "avionics": [diameter, length],  # Eq. 2.26
        "electrical_power_system": [diameter, length],  # Eq. 2.27, of the avionics
    }


def _declare_rows(comp, prefix, rows, all_rows, factor, dry, totals=()):
    """Declare each row's complex-step partials (its inputs and the dry-mass factor, which
    multiplies every row), the dry mass's (the union) and ``totals``' (dry mass + extra inputs)."""
    if set(rows) != set(all_rows):  # a row without a dependency entry would lose its partials
        raise RuntimeError(f"{comp.msginfo}: mass rows {sorted(set(all_rows) ^ set(rows))} lack dependencies")
    union = []
    for row, wrt in rows.items():
        if wrt:  # a zero row has no partials, not even to the factor
            comp.declare_partials(f"{prefix}:{row}", wrt + [factor], method="cs")
            union += [w for w in wrt + [factor] if w not in union]
    comp.declare_partials(dry, union, method="cs")
    for of, extra in totals:
        comp.declare_partials(of, union + [w for w in extra if w not in union], method="cs")
    return union


def _add_propulsion_inputs(comp, st):
    comp.add_input(f"{st}:thrust_vac", 1e5, units="N", desc="all engines")
    add_case_input(comp, f"{st}.engine.chamber_pressure_MPa", 7e6, units="Pa")
    add_case_input(comp, f"{st}.tanks.tank_pressure_MPa", 0.3e6, units="Pa", desc="Eq. 2.22")
    add_case_input(comp, f"{st}.tanks.pressurant_temperature_K", 300.0, desc="Eq. 2.22-2.23")
    add_case_input(comp, f"{st}.tanks.pressurant_pressure_MPa", 20e6, units="Pa", desc="storage, Eq. 2.22-2.23")
    for name, units in _TANK_INPUTS:
        comp.add_input(f"{st}:{name}", 1.0, units=units)


class UpperStageMass(om.ExplicitComponent):
    """Upper-stage dry mass by Table 2.1 rows (Eq. 2.17-2.28), total mass and propellant fraction.
    The stage's discrete choices are options (:meth:`case_options`), its numbers inputs."""

    def initialize(self):
        _declare_propulsion_options(self, "upper_stage")

    @staticmethod
    def case_options(config: CaseConfig) -> dict:
        return _propulsion_case_options(config.upper_stage)

    def setup(self):
        _add_propulsion_inputs(self, "upper_stage")
        self.add_input("upper_stage:length", 5.0, units="m")
        self.add_input("upper_stage:diameter", 2.0, units="m")
        add_case_input(self, "upper_stage.propellant_mass_kg", 5000.0)
        add_case_input(self, "mission.payload_mass_kg", 500.0)
        add_case_input(self, "uncertainty.upper_stage_dry_mass", 1.0, desc="dry-mass factor, section 4.4.1")
        for row in phys.UPPER_STAGE_ROWS:
            self.add_output(f"upper_stage:mass_breakdown:{row}", 1.0, units="kg", ref=100.0)
        self.add_output("upper_stage:dry_mass", 300.0, units="kg", ref=100.0)
        self.add_output("upper_stage:total_mass", 6000.0, units="kg", ref=1e3, desc="dry + propellant + payload")
        self.add_output("upper_stage:propellant_mass_fraction", 0.9, desc="propellant / total")
        rows = _propulsion_dependencies(self, "upper_stage", "upper_stage:diameter", "upper_stage:length")
        rows["payload_adapter"] = ["mission:payload_mass"]  # Eq. 2.28
        extra = ["upper_stage:propellant_mass", "mission:payload_mass"]  # total = dry + propellant + payload
        _declare_rows(self, "upper_stage:mass_breakdown", rows, phys.UPPER_STAGE_ROWS, "uncertainty:upper_stage_dry_mass",
                      "upper_stage:dry_mass", (("upper_stage:total_mass", extra),
                                                               ("upper_stage:propellant_mass_fraction", extra)))

    def compute(self, inputs, outputs):
        try:
            rows, dry = phys.upper_stage_breakdown(
                payload_mass=inputs["mission:payload_mass"][0],
                dry_mass_factor=inputs["uncertainty:upper_stage_dry_mass"][0],
                **_propulsion_kwargs(self, inputs, "upper_stage", inputs["upper_stage:diameter"][0],
                                     inputs["upper_stage:length"][0]))
        except ValueError as exc:
            raise om.AnalysisError(f"upper-stage mass: {exc}") from None
        for row, value in rows.items():
            outputs[f"upper_stage:mass_breakdown:{row}"] = value
        total = dry + inputs["upper_stage:propellant_mass"][0] + inputs["mission:payload_mass"][0]
        outputs["upper_stage:dry_mass"] = dry
        outputs["upper_stage:total_mass"] = total
        outputs["upper_stage:propellant_mass_fraction"] = inputs["upper_stage:propellant_mass"][0] / total


class FirstStageMass(om.ExplicitComponent):
    """First-stage dry mass by Table 2.1 rows (Eq. 2.17-2.32) for a given take-off mass.
    The stage's discrete choices are options (:meth:`case_options`), its numbers inputs."""

    def initialize(self):
        _declare_propulsion_options(self, "first_stage")
        self.options.declare("vertical_tail_count", types=int, default=1, lower=1,
                             desc="first_stage.vertical_tail.count: identical fins (Eq. 2.31 per fin)")

    @staticmethod
    def case_options(config: CaseConfig) -> dict:
        fs = config.first_stage
        return {**_propulsion_case_options(fs), "vertical_tail_count": fs.vertical_tail.count}

    def setup(self):
        _add_propulsion_inputs(self, "first_stage")
        self.add_input("vehicle:takeoff_mass", 4e4, units="kg", desc="take-off mass W_TO")
        self.add_input("upper_stage:total_mass", 6e3, units="kg", desc="payload of the first stage")
        self.add_input("first_stage:fuselage:length", 15.0, units="m")
        self.add_input("first_stage:fuselage:height", 2.4, units="m")
        self.add_input("first_stage:fuselage:equivalent_diameter", 2.4, units="m")
        for name, units in (("area", "m**2"), ("aspect_ratio", None), ("taper_ratio", None),
                            ("le_sweep", "rad"), ("thickness_to_chord", None)):
            self.add_input(f"first_stage:wing:{name}", 1.0, units=units)
        for name, units in (("area", "m**2"), ("aspect_ratio", None), ("taper_ratio", None),
                            ("quarter_chord_sweep", "rad"), ("arm", "m")):
            self.add_input(f"first_stage:vertical_tail:{name}", 1.0, units=units)
        add_case_input(self, "first_stage.vertical_tail.rudder_to_tail_area", 0.2, desc="S_r / S_v, Eq. 2.31")
        add_case_input(self, "first_stage.structure.ultimate_load_factor", 4.5)
        add_case_input(self, "first_stage.structure.dive_dynamic_pressure_kPa", 50e3, units="Pa")
        add_case_input(self, "first_stage.structure.max_mach_sea_level", 1.0)
        add_case_input(self, "uncertainty.first_stage_dry_mass", 1.0, desc="dry-mass factor, section 4.4.1")
        for row in phys.FIRST_STAGE_ROWS:
            self.add_output(f"first_stage:mass_breakdown:{row}", 100.0, units="kg", ref=1e3)
        self.add_output("first_stage:dry_mass", 7000.0, units="kg", ref=1e3)
        rows = _propulsion_dependencies(self, "first_stage", "first_stage:fuselage:equivalent_diameter",
                                        "first_stage:fuselage:length")
        w_to, n_ult = "vehicle:takeoff_mass", "first_stage:structure:ultimate_load_factor"
        rows.update({
            "payload_bay": ["upper_stage:total_mass"],  # Eq. 2.28 with the upper stage as payload
            # Eq. 2.30: q_dive, W_TO, l / h_f
            "fuselage": ["first_stage:structure:dive_dynamic_pressure", w_to, "first_stage:fuselage:length",
                         "first_stage:fuselage:height"],
            # Eq. 2.29: W_TO, n_ult, t/c, LE sweep, taper, AR, S
            "wing": [w_to, n_ult] + [f"first_stage:wing:{k}" for k in ("thickness_to_chord", "le_sweep",
                                                                       "taper_ratio", "aspect_ratio", "area")],
            # Eq. 2.31: W_TO, n_ult, S_v, M_max, S_r/S_v, l_v, AR_v, taper_v, c/4 sweep_v
            "vertical_tail": [w_to, n_ult, "first_stage:structure:max_mach_sea_level",
                              "first_stage:vertical_tail:rudder_to_tail_area"] + [
                f"first_stage:vertical_tail:{k}" for k in ("area", "arm", "aspect_ratio", "taper_ratio",
                                                           "quarter_chord_sweep")],
            "landing_gear": [w_to],  # Eq. 2.32
        })
        _declare_rows(self, "first_stage:mass_breakdown", rows, phys.FIRST_STAGE_ROWS, "uncertainty:first_stage_dry_mass",
                      "first_stage:dry_mass")

    def compute(self, inputs, outputs):
        v = lambda name: inputs[name][0]  # noqa: E731
        try:
            rows, dry = phys.first_stage_breakdown(
                takeoff_mass=v("vehicle:takeoff_mass"), upper_stage_mass=v("upper_stage:total_mass"),
                wing={k: v(f"first_stage:wing:{k}") for k in ("area", "aspect_ratio", "taper_ratio", "le_sweep",
                                                   "thickness_to_chord")},
                vertical_tail={"area": v("first_stage:vertical_tail:area"), "aspect_ratio": v("first_stage:vertical_tail:aspect_ratio"),
                               "taper_ratio": v("first_stage:vertical_tail:taper_ratio"),
                               "quarter_chord_sweep": v("first_stage:vertical_tail:quarter_chord_sweep"),
                               "tail_arm": v("first_stage:vertical_tail:arm"),
                               "rudder_to_tail_area": v("first_stage:vertical_tail:rudder_to_tail_area"),
                               "count": self.options["vertical_tail_count"]},
                fuselage_height=v("first_stage:fuselage:height"),
                ultimate_load_factor=v("first_stage:structure:ultimate_load_factor"),
                dive_dynamic_pressure=v("first_stage:structure:dive_dynamic_pressure"),
                max_mach_sea_level=v("first_stage:structure:max_mach_sea_level"),
                dry_mass_factor=v("uncertainty:first_stage_dry_mass"),
                **_propulsion_kwargs(self, inputs, "first_stage", v("first_stage:fuselage:equivalent_diameter"),
                                     v("first_stage:fuselage:length")))
        except ValueError as exc:
            raise om.AnalysisError(f"first-stage mass: {exc}") from None
        if not np.isfinite(np.real(dry)):
            raise om.AnalysisError(f"first-stage mass: dry mass not finite for take-off mass "
                                   f"{np.real(v('vehicle:takeoff_mass')):.1f} kg")
        for row, value in rows.items():
            outputs[f"first_stage:mass_breakdown:{row}"] = value
        outputs["first_stage:dry_mass"] = dry


class TakeoffMass(om.ExplicitComponent):
    """First-stage take-off mass = dry + propellant + upper-stage total (closes Fig. 2.6)."""

    def initialize(self):
        self.options.declare("initial_guess", default=4e4, desc="starting take-off mass [kg] of the loop")

    def setup(self):
        self.add_input("first_stage:dry_mass", 7000.0, units="kg")
        add_case_input(self, "first_stage.propellant_mass_kg", 3e4)
        self.add_input("upper_stage:total_mass", 6e3, units="kg")
        self.add_output("vehicle:takeoff_mass", self.options["initial_guess"], units="kg", ref=1e4)
        self.add_output("first_stage:propellant_mass_fraction", 0.7, desc="propellant / take-off mass")
        self.declare_partials("vehicle:takeoff_mass", "*", val=1.0)
        self.declare_partials("first_stage:propellant_mass_fraction", "*")

    def compute(self, inputs, outputs):
        total = inputs["first_stage:dry_mass"] + inputs["first_stage:propellant_mass"] + inputs["upper_stage:total_mass"]
        outputs["vehicle:takeoff_mass"] = total
        outputs["first_stage:propellant_mass_fraction"] = inputs["first_stage:propellant_mass"] / total

    def compute_partials(self, inputs, partials):
        total = inputs["first_stage:dry_mass"] + inputs["first_stage:propellant_mass"] + inputs["upper_stage:total_mass"]
        prop = inputs["first_stage:propellant_mass"]
        key = "first_stage:propellant_mass_fraction"
        partials[key, "first_stage:dry_mass"] = -prop / total**2
        partials[key, "upper_stage:total_mass"] = -prop / total**2
        partials[key, "first_stage:propellant_mass"] = 1.0 / total - prop / total**2
