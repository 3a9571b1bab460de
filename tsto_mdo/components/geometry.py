"""Vehicle geometry component (thin wrapper over tsto_mdo.physics.geometry, Eq. 2.9-2.16)."""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case import (CaseConfig, Engine, Fuselage, Tanks, attached_placement_parts, misplaced_part,
                    tail_placement_part, wing_placement_part)
from ..physics import geometry as geo
from ..physics.planform import panel_stations as planform_panel_stations
from ..physics.propellants import propellant_density
from .case_io import add_case_input, case_choices
from .errors import VehicleAnalysisError

STAGES = ("first_stage", "upper_stage")
# each stage's outputs: variable name within the stage, key of tsto_mdo.physics.geometry's result, units
STAGE_OUTPUTS = tuple((name.replace("engine_", "engine:"), name, units) for name, units in (
    ("fuel_volume", "m**3"), ("oxidizer_volume", "m**3"), ("fuel_tank_length", "m"), ("oxidizer_tank_length", "m"),
    ("fuel_tank_diameter", "m"), ("oxidizer_tank_diameter", "m"), ("engine_length", "m")))
BODY_OUTPUTS = (("length", "m", "first-stage (fuselage) length l_st1"),
                ("height", "m", "maximum fuselage height (h_f of Eq. 2.30)"),
                ("equivalent_diameter", "m", "diameter of the circle of the maximum section area"),
                ("nose_length", "m", "Eq. 2.16"),
                ("section_area", "m**2", "maximum cross-section"),
                ("section_perimeter", "m", "perimeter of the maximum cross-section"),
                ("wetted_area", "m**2", "fuselage wetted area"),
                ("volume", "m**3", "fuselage volume"),
                ("base_area", "m**2", "flat base area (base drag)"),
                ("boattail_length", "m", "length of the conical boat-tail (0: none)"))


class PlacementError(VehicleAnalysisError):
    """A wing, tail, surface or fairing position off the fuselage the model sized: a case-file
    error when the case's own design is run (the drivers make it one), an analysis failure
    at a design point an optimizer or a sweep chose. ``reason``: the sentence alone (OpenMDAO
    prefixes the message with the component's name)."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


def stage_densities(engine: Engine, tanks: Tanks) -> tuple[float, float]:
    """Fuel and oxidizer densities [kg/m3]: the case's override when > 0, else the propellant table."""
    rho_f = tanks.fuel_density_kg_m3 or propellant_density(engine.fuel)
    rho_o = tanks.oxidizer_density_kg_m3 or propellant_density(engine.oxidizer, engine.oxidizer_concentration)
    return float(rho_f), float(rho_o)


class GeometryComp(om.ExplicitComponent):
    """Tanks, engines, stage lengths and fuselage outer shape, series or parallel layout.

    Configuration: the case's switches and discrete choices are options (:meth:`case_options`
    gives them from a case); every number a design may vary is an input named by its case key.
    When the option ``upper_stage_diameter`` is 0 the upper-stage tanks are sized with the
    fuselage diameter (thesis, series layout; 0 switches the sizing rule), and the output
    ``upper_stage:diameter`` is the diameter used.

    Complex-step partials, declared for the pairs the physics couples (:meth:`dependencies`,
    one table); ``conditional_partials`` are the declared pairs that are zero on one side of
    an input-dependent branch (sphere or cylinder tank, parallel bay set by the tanks or by
    the upper stage), so they are declared and may be exactly zero at a given design.
    """

    def initialize(self):
        self.options.declare("n_stations", types=int, default=41, lower=5,
                             desc="stations of the fuselage area distribution")
        self.options.declare("n_wing_panels", types=int, default=1, lower=1, desc="panels of the wing")
        for st in STAGES:
            self.options.declare(f"{st}_engine_count", types=int, default=1, lower=1,
                                 desc=f"{st}.engine.count: engines sharing the thrust")
            for tank in ("fuel", "oxidizer"):
                self.options.declare(f"{st}_{tank}_density", types=float, lower=0.0, desc=(
                    f"{tank} density [kg/m**3]: {st}.tanks.{tank}_density_kg_m3, or the propellant table's"))
        self.options.declare("upper_stage_diameter", types=float, default=0.0, lower=0.0,
                             desc="upper_stage.diameter_m [m]; 0: the fuselage diameter")
        self.options.declare("layout", default="series", values=geo.LAYOUTS,
                             desc="first_stage.fuselage.layout")
        self.options.declare("own_length", types=bool, default=False,
                             desc="first_stage.fuselage.length_m > 0: the case's length replaces the packaging's")
        self.options.declare("boattail", types=bool, default=False,
                             desc="first_stage.fuselage.boattail_length_m > 0: a boat-tail to base_diameter_m")
        self.options.declare("wing_position_reference", default="root_trailing_edge",
                             values=case_choices(Fuselage, "wing_position_reference"),
                             desc="first_stage.fuselage.wing_position_reference")
        self.options.declare("attached_parts", types=tuple, default=(),
                             desc="further surfaces' and fairings' (key, position [m], part, extent [m], "
                                  "offset [m]) of tsto_mdo.case.attached_placement_parts")

    @staticmethod
    def case_options(config: CaseConfig) -> dict:
        """The options of a case (the groups build the component with them)."""
        fs, us = config.first_stage, config.upper_stage
        out = {"n_wing_panels": len(fs.wing.panels), "upper_stage_diameter": float(us.diameter_m),
               "layout": fs.fuselage.layout, "own_length": fs.fuselage.length_m > 0.0,
               "boattail": fs.fuselage.boattail_length_m > 0.0,
               "wing_position_reference": fs.fuselage.wing_position_reference,
               "attached_parts": tuple(attached_placement_parts(fs))}
        for st, cfg in (("first_stage", fs), ("upper_stage", us)):
            out[f"{st}_engine_count"] = cfg.engine.count
            out[f"{st}_fuel_density"], out[f"{st}_oxidizer_density"] = stage_densities(cfg.engine, cfg.tanks)
        return out

    def setup(self):
        o = self.options
        for st in STAGES:
            add_case_input(self, f"{st}.propellant_mass_kg", 1e4)
            add_case_input(self, f"{st}.engine.mixture_ratio", 3.0, desc="O/F by mass")
            self.add_input(f"{st}:thrust_vac", 1e5, units="N", desc="all engines")
            for name, _key, units in STAGE_OUTPUTS:
                self.add_output(f"{st}:{name}", 1.0, units=units)
        self.add_output("upper_stage:length", 5.0, units="m", desc="Eq. 2.9")
        self.add_output("upper_stage:diameter", 2.0, units="m", desc="diameter its tanks are sized with")
        add_case_input(self, "first_stage.fuselage.diameter_m", 2.4)
        add_case_input(self, "first_stage.fuselage.nose_length_to_diameter", 1.4, desc="Eq. 2.16")
        # an existing airframe's length, and a boat-tail: inputs only when the case sets them
        # (0 switches the rule: the packaging's length, a flat base of the whole section)
        if o["own_length"]:
            add_case_input(self, "first_stage.fuselage.length_m", 15.0)
        if o["boattail"]:
            for key in ("base_diameter_m", "boattail_length_m"):
                add_case_input(self, "first_stage.fuselage." + key, 1.0)
        add_case_input(self, "upper_stage.payload_length_m", 1.0)
        self._add_placement_inputs()
        for name, units, desc in BODY_OUTPUTS:
            self.add_output(f"first_stage:fuselage:{name}", 1.0, units=units, desc=desc)
        n = o["n_stations"]
        self.add_output("first_stage:fuselage:x", np.linspace(0.0, 1.0, n), units="m", desc="stations from the nose")
        self.add_output("first_stage:fuselage:area_distribution", np.ones(n), units="m**2", desc="cross-section at x")
        self.add_output("first_stage:vertical_tail:arm", 1.0, units="m", desc="l_v of Eq. 2.31")
        self.add_output("first_stage:fuselage:wing_root_te_to_base", 0.0, units="m",
                        desc="wing theoretical root trailing edge ahead of the fuselage base")
        deps, self.conditional_partials = self.dependencies()
        for of, wrt in deps.items():
            self.declare_partials(of, wrt, method="cs")

    def _add_placement_inputs(self):
        """The wing's and the vertical tail's dimensions and positions (Eq. 2.31, the placement check)."""
        # the panels place the wing's exposed root (the placement check only: no output uses them)
        n = self.options["n_wing_panels"]
        for key, value in (("root_chord_m", 5.0), ("tip_chord_m", 1.5), ("span_m", 10.0), ("le_sweep_deg", 45.0)):
            add_case_input(self, "first_stage.wing.panels[i]." + key, np.full(n, value))
        self.add_input("first_stage:wing:root_chord", 5.0, units="m")
        self.add_input("first_stage:wing:x_le_mac", 2.0, units="m")
        self.add_input("first_stage:wing:mac", 4.0, units="m")
        add_case_input(self, "first_stage.fuselage.wing_position_to_base_m", 0.0,
                       desc="the case's wing reference point ahead of the fuselage base")
        for key, value in (("root_chord_m", 2.5), ("tip_chord_m", 1.0), ("span_m", 2.2), ("le_sweep_deg", 45.0),
                           ("root_te_to_base_m", 0.0)):
            add_case_input(self, "first_stage.vertical_tail." + key, value)

    def dependencies(self) -> tuple[dict[str, list[str]], set[tuple[str, str]]]:
        """Inputs each output depends on (tsto_mdo.physics.geometry), and the branch pairs.

        Conservative: a pair is listed when any branch of the relations couples it.
        """
        deps, branch = self._stage_dependencies()
        branch |= self._body_dependencies(deps)
        deps.update(self._placement_dependencies())
        return deps, branch

    def _stage_dependencies(self):
        """Tanks, engines and the upper stage's length (Eq. 2.9-2.14)."""
        d_fus = "first_stage:fuselage:diameter"
        # the upper stage's tanks use the fuselage diameter when the case gives none, else a constant
        d_us = [d_fus] if self.options["upper_stage_diameter"] <= 0.0 else []
        prop = {st: [f"{st}:propellant_mass", f"{st}:engine:mixture_ratio"] for st in STAGES}
        diam = {"first_stage": [d_fus], "upper_stage": d_us}
        deps: dict[str, list[str]] = {}
        branch: set[tuple[str, str]] = set()
        for st in STAGES:
            for tank in ("fuel", "oxidizer"):
                # Eq. 2.10-2.11: V = M / rho, M from the propellant mass and O/F
                deps[f"{st}:{tank}_volume"] = prop[st]
                # Eq. 2.12-2.13: a sphere of the volume (length = diameter from V alone) or a
                # cylinder of the stage diameter (length from V and D, diameter = D)
                for dim in ("length", "diameter"):
                    deps[f"{st}:{tank}_tank_{dim}"] = prop[st] + diam[st]
                branch |= {(f"{st}:{tank}_tank_length", w) for w in diam[st]}
                branch |= {(f"{st}:{tank}_tank_diameter", w) for w in prop[st] + diam[st]}
            deps[f"{st}:engine:length"] = [f"{st}:thrust_vac"]  # Eq. 2.14, thrust per engine
        # Eq. 2.9: engine + tanks + payload
        deps["upper_stage:length"] = prop["upper_stage"] + d_us + ["upper_stage:thrust_vac",
                                                                   "upper_stage:payload_length"]
        branch |= {("upper_stage:length", w) for w in d_us}  # both tanks spheres: no diameter
        if d_us:
            deps["upper_stage:diameter"] = d_us  # else a constant of the case: no partials
        return deps, branch

    def _body_dependencies(self, deps) -> set[tuple[str, str]]:
        """The fuselage figures' entries of ``deps`` (added in place) and their branch pairs."""
        o, fus = self.options, "first_stage:fuselage"
        d_fus = fus + ":diameter"
        # cross-section (circle, or hull of the two circles), its equivalent diameter, the
        # nose (Eq. 2.16, l_nose/D of the equivalent diameter) and so the area distribution:
        # the fuselage diameter and the upper stage's (the fuselage's, or a constant)
        section = [d_fus]
        nose = section + [fus + ":nose_length_to_diameter"]
        for name in ("height", "equivalent_diameter", "section_area", "section_perimeter", "base_area"):
            deps[f"{fus}:{name}"] = section
        for name in ("nose_length", "area_distribution"):
            deps[f"{fus}:{name}"] = nose
        # Eq. 2.15 (series) or nose + max(tanks, upper stage) + engine (parallel); stations,
        # volume and wetted area from the length and the section
        length = nose + ["first_stage:propellant_mass", "first_stage:engine:mixture_ratio",
                         "first_stage:thrust_vac"] + [w for w in deps["upper_stage:length"] if w != d_fus]
        # an existing airframe's length (the case's override) replaces the packaging's
        override = [fus + ":given_length"] if o["own_length"] else []
        boattail = [fus + ":base_diameter", fus + ":given_boattail_length"] if o["boattail"] else []
        if override:  # the packaging's length no longer sets the body
            length = [w for w in length if w in nose]
        branch = set()
        for name in ("length", "x", "volume", "wetted_area"):
            deps[f"{fus}:{name}"] = length + override
            if o["layout"] == "parallel":  # the bay is the longer of the two
                branch |= {(f"{fus}:{name}", w) for w in length if w not in nose and w != "first_stage:thrust_vac"}
        if override:  # the case's length itself (the stations still follow the nose)
            deps[fus + ":length"] = override
        # a boat-tail shapes the stations' areas, the volume and the wetted area (not the
        # stations), and its base diameter sets the base
        for name in ("volume", "wetted_area", "area_distribution"):
            deps[f"{fus}:{name}"] = deps[f"{fus}:{name}"] + boattail
        if boattail:  # the boat-tail's stations move with the length
            deps[fus + ":boattail_length"] = [fus + ":given_boattail_length"]
            deps[fus + ":area_distribution"] += override + [w for w in length if w not in nose]
            deps[fus + ":base_area"] = [fus + ":base_diameter"]
        return branch

    def _placement_dependencies(self) -> dict[str, list[str]]:
        """The wing's root trailing edge and the tail arm (Eq. 2.31)."""
        # wing placed by the case's point: the root TE itself, or the MAC quarter chord
        wing = ["first_stage:wing:root_chord", "first_stage:wing:x_le_mac", "first_stage:wing:mac"]
        pos = "first_stage:fuselage:wing_position_to_base"
        mac_qc = self.options["wing_position_reference"] == "mac_quarter_chord"
        # Eq. 2.31 l_v: both quarter-chord points are placed from the fuselage base, so the
        # fuselage length cancels; with the MAC-quarter-chord rule the wing's point is the
        # case's position itself, so its chords and MAC cancel too
        return {"first_stage:fuselage:wing_root_te_to_base": [pos] + (wing if mac_qc else []),
                "first_stage:vertical_tail:arm": [pos] + ([] if mac_qc else wing) + [
                    "first_stage:vertical_tail:" + k
                    for k in ("root_chord", "tip_chord", "span", "le_sweep", "root_te_to_base")]}

    def _evaluate(self, inputs):
        o = self.options
        x = lambda name: inputs[name][0]  # noqa: E731
        d_fus = x("first_stage:fuselage:diameter")
        d_us = o["upper_stage_diameter"] if o["upper_stage_diameter"] > 0.0 else d_fus
        split = {st: geo.propellant_split(x(f"{st}:propellant_mass"), x(f"{st}:engine:mixture_ratio"))
                 for st in STAGES}
        out = geo.vehicle_geometry(
            fs_fuel_mass=split["first_stage"][0], fs_oxidizer_mass=split["first_stage"][1],
            fs_fuel_density=o["first_stage_fuel_density"], fs_oxidizer_density=o["first_stage_oxidizer_density"],
            fs_thrust_vac_per_engine=x("first_stage:thrust_vac") / o["first_stage_engine_count"],
            us_fuel_mass=split["upper_stage"][0], us_oxidizer_mass=split["upper_stage"][1],
            us_fuel_density=o["upper_stage_fuel_density"], us_oxidizer_density=o["upper_stage_oxidizer_density"],
            us_thrust_vac_per_engine=x("upper_stage:thrust_vac") / o["upper_stage_engine_count"],
            fuselage_diameter=d_fus, upper_stage_diameter=d_us, payload_length=x("upper_stage:payload_length"),
            nose_length_to_diameter=x("first_stage:fuselage:nose_length_to_diameter"), layout=o["layout"])
        if o["own_length"]:
            out["length"] = x("first_stage:fuselage:given_length") + 0.0 * out["length"]
        boattail = x("first_stage:fuselage:given_boattail_length") if o["boattail"] else 0.0
        base_area = (0.25 * np.pi * x("first_stage:fuselage:base_diameter") ** 2 if o["boattail"]
                     else out["section_area"])
        out["base_area"] = base_area
        out["boattail_length"] = boattail
        stations, area, perim = geo.body_distribution(out["length"], out["nose_length"], out["section_area"],
                                                      out["section_perimeter"], o["n_stations"], base_area, boattail)
        volume, wetted = geo.body_integrals(stations, area, perim)
        wing = (x("first_stage:wing:root_chord"), x("first_stage:wing:x_le_mac"), x("first_stage:wing:mac"))
        te_to_base = geo.wing_root_te_to_base(o["wing_position_reference"],
                                              x("first_stage:fuselage:wing_position_to_base"), *wing)
        vt = lambda k: x("first_stage:vertical_tail:" + k)  # noqa: E731
        arm = geo.wing_tail_arm(out["length"], *wing, vt("root_chord"), vt("tip_chord"), vt("span"),
                                vt("le_sweep") * (np.pi / 180.0), te_to_base, vt("root_te_to_base"))
        return out, stations, area, volume, wetted, arm, te_to_base

    def compute(self, inputs, outputs):
        try:
            out, x, area, volume, wetted, arm, te_to_base = self._evaluate(inputs)
        except ValueError as exc:
            raise om.AnalysisError(f"geometry: {exc}") from None
        for st in STAGES:
            for name, key, _u in STAGE_OUTPUTS:
                outputs[f"{st}:{name}"] = out[st][key]
        outputs["upper_stage:length"] = out["upper_stage"]["length"]
        own = self.options["upper_stage_diameter"]  # 0: the fuselage's
        outputs["upper_stage:diameter"] = own if own > 0.0 else inputs["first_stage:fuselage:diameter"]
        for name in ("length", "height", "equivalent_diameter", "nose_length", "section_area", "section_perimeter"):
            outputs[f"first_stage:fuselage:{name}"] = out[name]
        outputs["first_stage:fuselage:wetted_area"] = wetted
        outputs["first_stage:fuselage:volume"] = volume
        outputs["first_stage:fuselage:base_area"] = out["base_area"]
        outputs["first_stage:fuselage:boattail_length"] = out["boattail_length"]
        outputs["first_stage:fuselage:x"] = x
        outputs["first_stage:fuselage:area_distribution"] = area
        self._check_placement(inputs, np.real(out["length"]), np.real(te_to_base),
                              0.5 * np.real(out["equivalent_diameter"]))
        if np.real(arm) <= 0.0:
            raise om.AnalysisError(f"geometry: vertical tail quarter-chord point is not aft of the wing's "
                                   f"(l_v = {np.real(arm):.3f} m); move the tail aft or the wing forward")
        outputs["first_stage:vertical_tail:arm"] = arm
        outputs["first_stage:fuselage:wing_root_te_to_base"] = te_to_base

    def _check_placement(self, inputs, length: float, te_to_base: float, half_width: float) -> None:
        """Wing, tails, surfaces and fairings on the fuselage just sized (case.misplaced_part);
        the wing by its exposed root, where the panels leave the body's side."""
        real = lambda name: np.real(inputs[name])  # noqa: E731
        p = "first_stage:wing:panels:"
        y, x_le, _c = planform_panel_stations(real(p + "root_chord"), real(p + "tip_chord"), real(p + "span"),
                                              np.radians(real(p + "le_sweep")))
        position = float(real("first_stage:fuselage:wing_position_to_base")[0])
        root_chord = float(real("first_stage:wing:root_chord")[0])
        side_le = float(np.interp(min(half_width, y[-1]), y, x_le))  # aft of the theoretical root LE
        vt = lambda k: float(real("first_stage:vertical_tail:" + k)[0])  # noqa: E731
        parts = [wing_placement_part(self.options["wing_position_reference"], position,
                                     float(te_to_base) - position, root_chord - side_le),
                 tail_placement_part(vt("root_te_to_base"), vt("root_chord")), *self.options["attached_parts"]]
        problem = misplaced_part(parts, float(length), packaged=not self.options["own_length"])
        if problem:
            raise PlacementError(problem)
