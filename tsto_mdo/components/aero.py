"""OpenMDAO wrapper of the aerodynamic tables (thesis section 2.4): geometry in, tables out.

``Aerodynamics`` takes the planform panels, vertical tail and fuselage figures (the
vehicle model's outputs, with units) and gives CL(M, alpha), CD(M, alpha), the zero-lift
drag per Mach and the maximum L/D and its alpha per Mach; the assembled
:class:`~tsto_mdo.aero.table.AeroTable` of the last evaluation is kept as ``last_table``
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

from ..aero.geometry import AeroGeometry
from ..aero.tables import alpha_grid, build_aero_table, mach_grids
from ..physics.geometry import body_shape

# The component's inputs -> the Vehicle group's promoted outputs (one list for every model
# that holds the component: the mission and the vehicle-plus-aero chain of `tsto aero`)
AERO_INPUT_PROMOTES = [
    ("wing_root_chord", "wing:panels:root_chord"), ("wing_tip_chord", "wing:panels:tip_chord"),
    ("wing_span", "wing:panels:span"), ("wing_le_sweep", "wing:panels:le_sweep"),
    ("wing_thickness_to_chord", "wing:panels:thickness_to_chord"),
    ("wing_le_radius_to_chord", "wing:panels:le_radius_to_chord"),
    ("wing_max_thickness_location", "wing:panels:max_thickness_location"),
    ("vt_thickness_to_chord", "vertical_tail:thickness_to_chord"),
    ("vt_root_chord", "vertical_tail:root_chord"), ("vt_tip_chord", "vertical_tail:tip_chord"),
    ("vt_span", "vertical_tail:span"), ("vt_le_sweep", "vertical_tail:le_sweep"),
    ("fuselage_length", "fuselage:length"), ("nose_length", "fuselage:nose_length"),
    ("fuselage_section_area", "fuselage:section_area"),
    ("fuselage_section_perimeter", "fuselage:section_perimeter"),
    ("wing_root_te_to_base", "fuselage:wing_root_te_to_base"),
]
AERO_OUTPUT_PROMOTES = [(n, f"aero:{n}") for n in (
    "s_ref", "CL", "CD", "CD0", "max_lift_to_drag", "alpha_max_lift_to_drag", "max_lift_to_drag_subsonic")]


class Aerodynamics(om.ExplicitComponent):
    """Aero tables from geometry (Eq. 2.33-2.66 via :func:`tsto_mdo.aero.tables.build_aero_table`)."""

    def initialize(self):
        self.options.declare("config_aero", desc="tsto_mdo.case.Aero")
        self.options.declare("uncertainty", desc="tsto_mdo.case.Uncertainty")
        self.options.declare("n_panels", types=int, default=1)
        self.options.declare("fd_step", types=float, default=1e-6, desc="relative FD step")
        self.last_table = None

    def setup(self):
        n = self.options["n_panels"]
        m_sub, m_sup = mach_grids(self.options["config_aero"])
        self._mach = np.concatenate([m_sub, m_sup])
        self._alpha = alpha_grid(self.options["config_aero"])
        n_m, n_a = self._mach.size, self._alpha.size
        self.add_input("wing_root_chord", np.full(n, 5.72), units="m")
        self.add_input("wing_tip_chord", np.full(n, 1.45), units="m")
        self.add_input("wing_span", np.full(n, 11.35), units="m", desc="both halves")
        self.add_input("wing_le_sweep", np.full(n, 45.0), units="deg")
        self.add_input("wing_thickness_to_chord", np.full(n, 0.08))
        self.add_input("wing_le_radius_to_chord", np.full(n, 0.01))
        self.add_input("wing_max_thickness_location", np.full(n, 0.4))
        self.add_input("vt_root_chord", 2.5, units="m")
        self.add_input("vt_tip_chord", 1.0, units="m")
        self.add_input("vt_span", 2.2, units="m")
        self.add_input("vt_le_sweep", 45.0, units="deg")
        self.add_input("vt_thickness_to_chord", 0.06)
        self.add_input("fuselage_length", 15.6, units="m")
        self.add_input("nose_length", 3.36, units="m")
        self.add_input("fuselage_section_area", 0.25 * np.pi * 2.4**2, units="m**2")
        self.add_input("fuselage_section_perimeter", np.pi * 2.4, units="m")
        self.add_input("wing_root_te_to_base", 0.0, units="m",
                       desc="wing theoretical root trailing edge ahead of the fuselage base")
        self.add_output("CL", np.zeros((n_m, n_a)), desc="lift coefficient on S_ref, rows Mach")
        self.add_output("CD", np.ones((n_m, n_a)), desc="drag coefficient on S_ref")
        self.add_output("CD0", np.ones(n_m), desc="zero-lift drag per Mach (factors applied)")
        self.add_output("max_lift_to_drag", np.ones(n_m))
        self.add_output("alpha_max_lift_to_drag", np.ones(n_m), units="deg")
        self.add_output("max_lift_to_drag_subsonic", 1.0)
        self.add_output("s_ref", 40.0, units="m**2")
        self.declare_partials(["CL", "CD", "CD0", "max_lift_to_drag", "max_lift_to_drag_subsonic"],
                              "*", method="fd", step=self.options["fd_step"], step_calc="rel_avg")
        self.declare_partials("s_ref", ["wing_root_chord", "wing_tip_chord", "wing_span", "wing_le_sweep"],
                              method="fd", step=self.options["fd_step"], step_calc="rel_avg")

    def _geometry(self, inputs) -> AeroGeometry:
        body = body_shape(float(inputs["fuselage_length"][0]), float(inputs["nose_length"][0]),
                          float(inputs["fuselage_section_area"][0]),
                          float(inputs["fuselage_section_perimeter"][0]))
        return AeroGeometry(
            root_chords=inputs["wing_root_chord"].copy(), tip_chords=inputs["wing_tip_chord"].copy(),
            spans=inputs["wing_span"].copy(), le_sweeps=np.radians(inputs["wing_le_sweep"]),
            thickness_to_chord=inputs["wing_thickness_to_chord"].copy(),
            le_radius_to_chord=inputs["wing_le_radius_to_chord"].copy(),
            max_thickness_location=inputs["wing_max_thickness_location"].copy(),
            vt_root_chord=float(inputs["vt_root_chord"][0]), vt_tip_chord=float(inputs["vt_tip_chord"][0]),
            vt_span=float(inputs["vt_span"][0]), vt_le_sweep=float(np.radians(inputs["vt_le_sweep"][0])),
            vt_thickness_to_chord=float(inputs["vt_thickness_to_chord"][0]), body=body,
            wing_root_te_to_base=float(inputs["wing_root_te_to_base"][0]))

    def compute(self, inputs, outputs):
        try:
            table = build_aero_table(self._geometry(inputs), self.options["config_aero"],
                                     self.options["uncertainty"])
        except (ValueError, FloatingPointError) as exc:
            raise om.AnalysisError(f"aerodynamic table could not be built: {exc}") from exc
        outputs["CL"] = table.cl
        outputs["CD"] = table.cd
        outputs["CD0"] = table.extra["cd0"]
        alpha, ld = table.max_lift_to_drag()
        outputs["max_lift_to_drag"] = ld
        outputs["alpha_max_lift_to_drag"] = alpha
        outputs["max_lift_to_drag_subsonic"] = float(np.max(ld[table.mach < 1.0]))
        outputs["s_ref"] = table.s_ref
        if not self.under_approx:
            self.last_table = table
