"""Vehicle geometry component (thin wrapper over tsto_mdo.physics.geometry, Eq. 2.9-2.16)."""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case import CaseConfig, Engine, Tanks
from ..physics import geometry as geo
from ..physics.propellants import propellant_density

STAGE_OUTPUTS = (("fuel_volume", "m**3"), ("oxidizer_volume", "m**3"), ("fuel_tank_length", "m"),
                 ("oxidizer_tank_length", "m"), ("fuel_tank_diameter", "m"), ("oxidizer_tank_diameter", "m"),
                 ("engine_length", "m"))
BODY_OUTPUTS = (("length", "m", "first-stage (fuselage) length l_st1"),
                ("height", "m", "maximum fuselage height (h_f of Eq. 2.30)"),
                ("equivalent_diameter", "m", "diameter of the circle of the maximum section area"),
                ("nose_length", "m", "Eq. 2.16"),
                ("section_area", "m**2", "maximum cross-section"),
                ("section_perimeter", "m", "perimeter of the maximum cross-section"),
                ("wetted_area", "m**2", "fuselage wetted area"),
                ("volume", "m**3", "fuselage volume"),
                ("base_area", "m**2", "flat base area (base drag)"))


def stage_densities(engine: Engine, tanks: Tanks) -> tuple[float, float]:
    """Fuel and oxidizer densities [kg/m3]: the case's override when > 0, else the propellant table."""
    rho_f = tanks.fuel_density_kg_m3 or propellant_density(engine.fuel)
    rho_o = tanks.oxidizer_density_kg_m3 or propellant_density(engine.oxidizer, engine.oxidizer_concentration)
    return float(rho_f), float(rho_o)


class GeometryComp(om.ExplicitComponent):
    """Tanks, engines, stage lengths and fuselage outer shape, series or parallel layout.

    When the case's ``upper_stage.diameter_m`` is 0 the upper-stage tanks are sized with
    the fuselage diameter (thesis, series layout) and there is no ``upper_stage:diameter``
    input. Complex-step partials.
    """

    def initialize(self):
        self.options.declare("config", types=CaseConfig)
        self.options.declare("n_stations", types=int, default=41, lower=5,
                             desc="stations of the fuselage area distribution")

    def setup(self):
        c = self.options["config"]
        fs, us = c.first_stage, c.upper_stage
        self._rho = {"first_stage": stage_densities(fs.engine, fs.tanks),
                     "upper_stage": stage_densities(us.engine, us.tanks)}
        self._own_us_diameter = us.diameter_m > 0.0
        for st, cfg in (("first_stage", fs), ("upper_stage", us)):
            self.add_input(f"{st}:propellant_mass", cfg.propellant_mass_kg, units="kg")
            self.add_input(f"{st}:mixture_ratio", cfg.engine.mixture_ratio, desc="O/F by mass")
            self.add_input(f"{st}:thrust_vac", 1e5, units="N", desc="all engines")
            for name, units in STAGE_OUTPUTS:
                self.add_output(f"{st}:{name}", 1.0, units=units)
        self.add_output("upper_stage:length", 5.0, units="m", desc="Eq. 2.9")
        self.add_output("upper_stage:body_diameter", 2.0, units="m", desc="diameter its tanks are sized with")
        self.add_input("fuselage:diameter", fs.fuselage.diameter_m, units="m")
        if self._own_us_diameter:
            self.add_input("upper_stage:diameter", us.diameter_m, units="m")
        self.add_input("upper_stage:payload_length", us.payload_length_m, units="m")
        self.add_input("wing:root_chord", 5.0, units="m")
        self.add_input("wing:x_le_mac", 2.0, units="m")
        self.add_input("wing:mac", 4.0, units="m")
        self.add_input("fuselage:wing_position_to_base", fs.fuselage.wing_position_to_base_m, units="m",
                       desc="the case's wing reference point ahead of the fuselage base")
        vt = fs.vertical_tail
        self.add_input("vertical_tail:root_chord", vt.root_chord_m, units="m")
        self.add_input("vertical_tail:tip_chord", vt.tip_chord_m, units="m")
        self.add_input("vertical_tail:span", vt.span_m, units="m")
        self.add_input("vertical_tail:le_sweep", vt.le_sweep_deg, units="deg")
        for name, units, desc in BODY_OUTPUTS:
            self.add_output(f"fuselage:{name}", 1.0, units=units, desc=desc)
        n = self.options["n_stations"]
        self.add_output("fuselage:x", np.linspace(0.0, 1.0, n), units="m", desc="stations from the nose")
        self.add_output("fuselage:area_distribution", np.ones(n), units="m**2", desc="cross-section at x")
        self.add_output("vertical_tail:arm", 1.0, units="m", desc="l_v of Eq. 2.31")
        self.add_output("fuselage:wing_root_te_to_base", 0.0, units="m",
                        desc="wing theoretical root trailing edge ahead of the fuselage base")
        self.declare_partials("*", "*", method="cs")

    def _evaluate(self, inputs):
        c = self.options["config"]
        fs, us = c.first_stage, c.upper_stage
        d_fus = inputs["fuselage:diameter"][0]
        d_us = inputs["upper_stage:diameter"][0] if self._own_us_diameter else d_fus
        split = {st: geo.propellant_split(inputs[f"{st}:propellant_mass"][0], inputs[f"{st}:mixture_ratio"][0])
                 for st in ("first_stage", "upper_stage")}
        (rf1, ro1), (rf2, ro2) = self._rho["first_stage"], self._rho["upper_stage"]
        out = geo.vehicle_geometry(
            fs_fuel_mass=split["first_stage"][0], fs_oxidizer_mass=split["first_stage"][1],
            fs_fuel_density=rf1, fs_oxidizer_density=ro1,
            fs_thrust_vac_per_engine=inputs["first_stage:thrust_vac"][0] / fs.engine.count,
            us_fuel_mass=split["upper_stage"][0], us_oxidizer_mass=split["upper_stage"][1],
            us_fuel_density=rf2, us_oxidizer_density=ro2,
            us_thrust_vac_per_engine=inputs["upper_stage:thrust_vac"][0] / us.engine.count,
            fuselage_diameter=d_fus, upper_stage_diameter=d_us,
            payload_length=inputs["upper_stage:payload_length"][0],
            nose_length_to_diameter=fs.fuselage.nose_length_to_diameter, layout=fs.fuselage.layout)
        x, area, perim = geo.body_distribution(out["length"], out["nose_length"], out["section_area"],
                                               out["section_perimeter"], self.options["n_stations"])
        volume, wetted = geo.body_integrals(x, area, perim)
        te_to_base = geo.wing_root_te_to_base(fs.fuselage.wing_position_reference,
                                              inputs["fuselage:wing_position_to_base"][0],
                                              inputs["wing:root_chord"][0], inputs["wing:x_le_mac"][0],
                                              inputs["wing:mac"][0])
        arm = geo.wing_tail_arm(out["length"], inputs["wing:root_chord"][0], inputs["wing:x_le_mac"][0],
                                inputs["wing:mac"][0], inputs["vertical_tail:root_chord"][0],
                                inputs["vertical_tail:tip_chord"][0], inputs["vertical_tail:span"][0],
                                inputs["vertical_tail:le_sweep"][0] * (np.pi / 180.0),
                                te_to_base, fs.vertical_tail.root_te_to_base_m)
        return out, x, area, volume, wetted, arm, te_to_base

    def compute(self, inputs, outputs):
        try:
            out, x, area, volume, wetted, arm, te_to_base = self._evaluate(inputs)
        except ValueError as exc:
            raise om.AnalysisError(f"geometry: {exc}") from None
        for st in ("first_stage", "upper_stage"):
            for name, _u in STAGE_OUTPUTS:
                outputs[f"{st}:{name}"] = out[st][name]
        outputs["upper_stage:length"] = out["upper_stage"]["length"]
        outputs["upper_stage:body_diameter"] = (inputs["upper_stage:diameter"] if self._own_us_diameter
                                                else inputs["fuselage:diameter"])
        for name in ("length", "height", "equivalent_diameter", "nose_length", "section_area", "section_perimeter"):
            outputs[f"fuselage:{name}"] = out[name]
        outputs["fuselage:wetted_area"] = wetted
        outputs["fuselage:volume"] = volume
        outputs["fuselage:base_area"] = out["section_area"]
        outputs["fuselage:x"] = x
        outputs["fuselage:area_distribution"] = area
        if np.real(arm) <= 0.0:
            raise om.AnalysisError(f"geometry: vertical tail quarter-chord point is not aft of the wing's "
                                   f"(l_v = {np.real(arm):.3f} m); move the tail aft or the wing forward")
        outputs["vertical_tail:arm"] = arm
        outputs["fuselage:wing_root_te_to_base"] = te_to_base
