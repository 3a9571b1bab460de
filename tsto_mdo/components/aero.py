"""OpenMDAO wrapper of the aerodynamic tables (thesis section 2.4): geometry in, tables out.

``Aerodynamics`` takes the planform panels, vertical tail and fuselage figures (the
vehicle model's outputs, with units) and gives CL(M, alpha), CD(M, alpha), the zero-lift
drag per Mach and the maximum L/D and its alpha per Mach; the assembled
:class:`~tsto_mdo.aero.table.AeroTable` of the last evaluation is kept as ``last_run``
for reporting (not as a discrete output: Newton solvers refuse groups holding those).

One component rather than a subsonic/supersonic pair: the supersonic rows need the
subsonic friction drag and Reynolds number, and the table builder (one place) does the
joining. Partials: finite differences, because the vortex-lattice back end is a black
box at the table level (AVL's adjoint gives dCL/dgeometry of single solves, not of the
whole friction + suction + table assembly); the table cache keeps repeated evaluations
at the same point free.
"""
from __future__ import annotations


import numpy as np
import openmdao.api as om

from .. import names, registry
from ..aero.avl import LatticeGeometryError
from ..aero.geometry import LAYOUT_CHOICES, AeroGeometry, aero_geometry, layout_choices
from ..aero.tables import alpha_grid, build_aero_table, mach_grids
from ..case import Aero, CaseConfig, Uncertainty, VerticalTail
from ..physics.geometry import body_shape
from .case_io import add_case_input, case_choices, schema_options
from .geometry import PlacementError

W = "first_stage:wing:panels:"  # the case's panel arrays (tsto_mdo.names)
FUS = "first_stage:fuselage:"  # the geometry component's outputs
REF = "first_stage:reference:"
SURFACE_KEYS = ("root_chord_m", "tip_chord_m", "span_m", "le_sweep_deg", "thickness_to_chord",
                "max_thickness_location", "base_thickness_to_chord", "cant_deg", "root_te_to_base_m",
                "lateral_position_m")
FAIRING_KEYS = ("length_m", "wetted_area_m2", "frontal_area_m2", "base_area_m2", "aft_end_to_base_m")
# the [uncertainty] factors the table applies (tsto_mdo.aero.tables): inputs, so that a sweep or
# `tsto uq` sets them on one problem instead of rebuilding it per value
UNCERTAINTY_FACTORS = ("cd0_subsonic", "cdi_subsonic", "cd0_supersonic", "cdi_supersonic",
                       "hypersonic_lift", "base_drag")
AERO_FIGURES = tuple(k.split(".", 1)[1] for k in registry.summary_keys("aero"))  # the summary's aero keys


# the [aero] keys the table builder reads (all but the excrescence fraction, an input), each with
# its declare() arguments: the schema's default, and its type or allowed values
TABLE_SETTINGS = tuple((name, kw) for name, _path, kw in
                       schema_options(Aero(), "aero", skip=("excrescence_drag_fraction",)))


class Aerodynamics(om.ExplicitComponent):
    """Aero tables from geometry (Eq. 2.33-2.66 via :func:`tsto_mdo.aero.tables.build_aero_table`).

    Options: the table's settings (the case's [aero] keys but the excrescence fraction, by
    their names) and the airframe's discrete choices
    (:data:`tsto_mdo.aero.geometry.LAYOUT_CHOICES`); :meth:`case_options` gives both from a
    case. Every dimension and factor is an input named by its case key.
    """

    def initialize(self):
        self.options.declare("n_panels", types=int, default=1, lower=1, desc="panels of the wing")
        self.options.declare("fd_step", types=float, default=1e-6, desc="relative FD step")
        for name, kw in TABLE_SETTINGS:
            self.options.declare(name, **kw)
        self.options.declare("vt_count", types=int, default=1, lower=1, desc="first_stage.vertical_tail.count")
        self.options.declare("vt_section", default="naca", values=case_choices(VerticalTail, "section"),
                             desc="first_stage.vertical_tail.section")
        for name, what in (("surface_roles", "role"), ("surface_sections", "section"), ("surface_counts", "count")):
            self.options.declare(name, types=tuple, default=(), desc=f"first_stage.surfaces[i].{what}, per surface")
        for name, what in (("fairing_names", "name"), ("fairing_counts", "count")):
            self.options.declare(name, types=tuple, default=(), desc=f"first_stage.fairings[i].{what}, per fairing")
        self.options.declare("own_reference", types=tuple, default=(),
                             desc="of 'area', 'span', 'chord': the first_stage.reference dimensions the case "
                                  "gives (> 0); the others are the wing's")
        self.last_run = None

    @staticmethod
    def case_options(config: CaseConfig) -> dict:
        """The options of a case (the groups build the component with them)."""
        return {"n_panels": len(config.first_stage.wing.panels),
                **{name: getattr(config.aero, name) for name, _kw in TABLE_SETTINGS},
                **layout_choices(config.first_stage)}

    def setup(self):
        o = self.options
        self._settings = Aero(**{name: o[name] for name, _kw in TABLE_SETTINGS})  # the builder's argument
        n = o["n_panels"]
        m_sub, m_sup = mach_grids(self._settings)
        self._mach = np.concatenate([m_sub, m_sup])
        self._alpha = alpha_grid(self._settings)
        n_m, n_a = self._mach.size, self._alpha.size
        w = "first_stage.wing.panels[i]."
        add_case_input(self, w + "root_chord_m", np.full(n, 5.72))
        add_case_input(self, w + "tip_chord_m", np.full(n, 1.45))
        add_case_input(self, w + "span_m", np.full(n, 11.35), desc="both halves")
        add_case_input(self, w + "le_sweep_deg", np.full(n, 45.0))
        add_case_input(self, w + "thickness_to_chord", np.full(n, 0.08))
        add_case_input(self, w + "le_radius_to_chord", np.full(n, 0.01))
        add_case_input(self, w + "max_thickness_location", np.full(n, 0.4))
        for key, val in (("root_chord_m", 2.5), ("tip_chord_m", 1.0), ("span_m", 2.2), ("le_sweep_deg", 45.0),
                         ("thickness_to_chord", 0.06), ("cant_deg", 0.0), ("base_thickness_to_chord", 0.0),
                         ("root_te_to_base_m", 0.0), ("lateral_position_m", 0.0)):
            add_case_input(self, "first_stage.vertical_tail." + key, val)
        if o["surface_roles"]:
            for key in SURFACE_KEYS:
                add_case_input(self, "first_stage.surfaces[i]." + key, np.ones(len(o["surface_roles"])))
        if o["fairing_names"]:
            for key in FAIRING_KEYS:
                add_case_input(self, "first_stage.fairings[i]." + key, np.ones(len(o["fairing_names"])))
        for key in ("area_m2", "span_m", "chord_m"):
            add_case_input(self, "first_stage.reference." + key, 0.0)
        add_case_input(self, "aero.excrescence_drag_fraction", 0.05)
        for key in UNCERTAINTY_FACTORS:  # default 1: a component used alone
            add_case_input(self, "uncertainty." + key, 1.0)
        add_case_input(self, "first_stage.fuselage.nose_radius_m", 0.0)
        self.add_input(FUS + "length", 15.6, units="m")
        self.add_input(FUS + "nose_length", 3.36, units="m")
        self.add_input(FUS + "section_area", 0.25 * np.pi * 2.4**2, units="m**2")
        self.add_input(FUS + "section_perimeter", np.pi * 2.4, units="m")
        self.add_input(FUS + "base_area", 0.25 * np.pi * 2.4**2, units="m**2")
        self.add_input(FUS + "boattail_length", 0.0, units="m")
        self.add_input("first_stage:exit_area", 0.0, units="m**2", desc="nozzle exits, all engines")
        self.add_input(FUS + "wing_root_te_to_base", 0.0, units="m",
                       desc="wing theoretical root trailing edge ahead of the fuselage base")
        self.add_output("aero:CL", np.zeros((n_m, n_a)), desc="lift coefficient on S_ref, rows Mach")
        self.add_output("aero:CD", np.ones((n_m, n_a)), desc="drag coefficient on S_ref")
        self.add_output("aero:CD0", np.ones(n_m), desc="zero-lift drag per Mach (factors applied)")
        self.add_output("aero:CD_plume_relief", np.zeros(n_m),
                        desc="base drag the exhaust plume takes away in powered flight, per Mach")
        self.add_output("aero:max_lift_to_drag", np.ones(n_m))
        self.add_output("aero:alpha_max_lift_to_drag", np.ones(n_m), units="deg")
        for key in AERO_FIGURES:  # the summary's figures of the table (AeroTable.summary_figures)
            self.add_output(names.variable("aero." + key), 1.0, units=names.units("aero." + key))
        # relative steps; an input at 0 (a fin's trailing edge at the base) takes the step as
        # absolute (OpenMDAO's own minimum, 1e-12, is a roundoff-sized step: 2 % noise)
        fd = dict(method="fd", step=self.options["fd_step"], step_calc="rel_avg",
                  minimum_step=self.options["fd_step"])
        self.declare_partials(["aero:CL", "aero:CD", "aero:CD0", "aero:CD_plume_relief", "aero:max_lift_to_drag",
                               "aero:max_lift_to_drag_subsonic", "aero:max_lift_to_drag_mach_0_3"], "*", **fd)
        self.declare_partials("aero:reference_area", [W + "root_chord", W + "tip_chord", W + "span", W + "le_sweep",
                                                      REF + "area"], **fd)

    def _geometry(self, inputs) -> AeroGeometry:
        """The inputs' AeroGeometry by the one builder (tsto_mdo.aero.geometry.aero_geometry)."""
        f = lambda name: float(inputs[name][0])  # noqa: E731
        body = body_shape(f(FUS + "length"), f(FUS + "nose_length"), f(FUS + "section_area"),
                          f(FUS + "section_perimeter"), base_area=f(FUS + "base_area"),
                          boattail_length=f(FUS + "boattail_length"))
        return aero_geometry(lambda key: inputs[names.variable(key)], body,
                             wing_root_te_to_base=f(FUS + "wing_root_te_to_base"),
                             nozzle_exit_area=f("first_stage:exit_area"),
                             **{k: self.options[k] for k in LAYOUT_CHOICES})

    def compute(self, inputs, outputs):
        try:
            factors = {k: float(inputs["uncertainty:" + k][0]) for k in UNCERTAINTY_FACTORS}
            table = build_aero_table(self._geometry(inputs), self._settings, Uncertainty(**factors))
        except LatticeGeometryError as exc:  # the airframe as described: a case error for its own design
            raise PlacementError(f"the vortex lattice cannot take this airframe: {exc}") from exc
        except (ValueError, FloatingPointError) as exc:
            raise om.AnalysisError(f"aerodynamic table could not be built: {exc}") from exc
        outputs["aero:CL"] = table.cl
        outputs["aero:CD"] = table.cd
        outputs["aero:CD0"] = table.extra["cd0"]
        outputs["aero:CD_plume_relief"] = table.extra["cd_plume_relief"]
        alpha, ld = table.max_lift_to_drag()
        outputs["aero:max_lift_to_drag"] = ld
        outputs["aero:alpha_max_lift_to_drag"] = alpha
        for key, value in table.summary_figures().items():
            outputs[names.variable("aero." + key)] = value
        if not self.under_approx:
            self.last_run = table
