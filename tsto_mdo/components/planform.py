"""Wing and vertical-tail planform component (thin wrapper over tsto_mdo.physics.planform)."""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..physics.planform import planform_properties, vertical_tail_properties
from .case_io import add_case_input

# (output name, Planform attribute, units, description)
WING_OUTPUTS = (
    ("area", "area", "m**2", "reference area S"),
    ("span", "span", "m", "span b"),
    ("aspect_ratio", "aspect_ratio", None, "b^2/S"),
    ("taper_ratio", "taper_ratio", None, "tip/root chord"),
    ("mac", "mac", "m", "mean aerodynamic chord"),
    ("y_mac", "y_mac", "m", "spanwise station of the MAC"),
    ("x_le_mac", "x_le_mac", "m", "LE of the MAC aft of the root LE"),
    ("le_sweep", "le_sweep", "rad", "area-weighted LE sweep"),
    ("te_sweep", "te_sweep", "rad", "area-weighted TE sweep"),
    ("quarter_chord_sweep", "quarter_chord_sweep", "rad", "area-weighted c/4 sweep"),
    ("root_chord", "root_chord", "m", "root chord"),
    ("tip_chord", "tip_chord", "m", "tip chord"),
    ("thickness_to_chord", "thickness_to_chord", None, "area-weighted t/c"),
    ("le_radius", "le_radius", "m", "LE radius at the MAC (nose radius for Eq. 3.8)"),
)
TAIL_OUTPUTS = (
    ("area", "m**2"), ("aspect_ratio", None), ("taper_ratio", None),
    ("quarter_chord_sweep", "rad"), ("mac", "m"),
)


class PlanformComp(om.ExplicitComponent):
    """Wing of ``n_panels`` spanwise panels and a single vertical tail (section 2.2/2.4).

    Inputs are the case keys ``first_stage.wing.panels[i].*`` (arrays over the panels; span
    counts both halves) and ``first_stage.vertical_tail.*``; outputs
    ``first_stage:wing:<property>`` and ``first_stage:vertical_tail:<property>``.
    Complex-step partials of the pairs the relations couple (:meth:`dependencies`).
    """

    def initialize(self):
        self.options.declare("n_panels", types=int, default=1, lower=1)

    def setup(self):
        n = self.options["n_panels"]
        w = "first_stage.wing.panels[i]."
        add_case_input(self, w + "root_chord_m", np.full(n, 5.0))
        add_case_input(self, w + "tip_chord_m", np.full(n, 1.5))
        add_case_input(self, w + "span_m", np.full(n, 10.0), desc="both halves")
        add_case_input(self, w + "le_sweep_deg", np.full(n, 45.0))
        add_case_input(self, w + "thickness_to_chord", np.full(n, 0.08))
        add_case_input(self, w + "le_radius_to_chord", np.full(n, 0.01))
        for key, val in (("root_chord_m", 2.5), ("tip_chord_m", 1.0), ("span_m", 2.2), ("le_sweep_deg", 45.0)):
            add_case_input(self, "first_stage.vertical_tail." + key, val)
        for name, _attr, units, desc in WING_OUTPUTS:
            self.add_output(f"first_stage:wing:{name}", 1.0, units=units, desc=desc)
        for name, units in TAIL_OUTPUTS:
            self.add_output(f"first_stage:vertical_tail:{name}", 1.0, units=units)
        # declared pairs that are exactly zero at some designs: the area weights of the t/c
        # average when every panel has the same t/c (the weights sum to 1)
        self.conditional_partials = set()
        if self.options["n_panels"] > 1:
            self.conditional_partials = {("first_stage:wing:thickness_to_chord", "first_stage:wing:panels:" + k)
                                         for k in ("root_chord", "tip_chord", "span")}
        for of, wrt in self.dependencies().items():
            for name, cols in wrt:
                if cols is None:  # every panel
                    self.declare_partials(of, name, method="cs")
                else:
                    self.declare_partials(of, name, rows=np.zeros(len(cols), dtype=int), cols=cols, method="cs")

    def dependencies(self) -> dict[str, list[tuple[str, list[int] | None]]]:
        """(input, panel columns or None for all) of each output (tsto_mdo.physics.planform).

        Conservative: every pair some design couples. The stations are the root chord of
        the first panel and the tip chord of every panel (a panel's root chord beyond the
        first is its inboard neighbour's tip, not read); with more than one panel the
        area-weighted figures also depend on the panel areas (chords and spans).
        """
        n = self.options["n_panels"]
        w, vt = "first_stage:wing:panels:", "first_stage:vertical_tail:"
        root, tips, tip = (w + "root_chord", [0]), (w + "tip_chord", None), (w + "tip_chord", [n - 1])
        spans, sweeps = (w + "span", None), (w + "le_sweep", None)
        chords = [root, tips]
        areas = chords + [spans]  # trapezoid areas, so the weights of the averages
        weights = areas if n > 1 else []  # one panel: weight 1
        wing = {
            "area": areas, "span": [spans], "aspect_ratio": areas,
            "taper_ratio": [root, tip], "root_chord": [root], "tip_chord": [tip],
            "mac": chords + weights[2:],  # per-trapezoid MAC from its chords, area-weighted
            "y_mac": areas, "x_le_mac": areas + [sweeps],  # spanwise station, and LE x along the sweeps
            "le_sweep": [sweeps] + weights,  # per panel the sweep itself
            "te_sweep": areas + [sweeps], "quarter_chord_sweep": areas + [sweeps],  # x_le + f c over y
            "thickness_to_chord": [(w + "thickness_to_chord", None)] + weights,
            "le_radius": [(w + "le_radius_to_chord", None)] + chords + weights[2:],  # (r/c) x MAC
        }
        tail = {  # a single trapezoid: root and tip chord, span, LE sweep
            "area": [vt + "root_chord", vt + "tip_chord", vt + "span"],
            "aspect_ratio": [vt + "root_chord", vt + "tip_chord", vt + "span"],
            "taper_ratio": [vt + "root_chord", vt + "tip_chord"],
            "quarter_chord_sweep": [vt + "root_chord", vt + "tip_chord", vt + "span", vt + "le_sweep"],
            "mac": [vt + "root_chord", vt + "tip_chord"],
        }
        deps = {f"first_stage:wing:{k}": v for k, v in wing.items()}
        deps.update({f"first_stage:vertical_tail:{k}": [(name, None) for name in v] for k, v in tail.items()})
        return deps

    def compute(self, inputs, outputs):
        for name in ("first_stage:wing:panels:root_chord", "first_stage:wing:panels:span"):
            if np.any(np.real(inputs[name]) <= 0.0):
                raise om.AnalysisError(f"{name} must be > 0, got {inputs[name]}")
        p = planform_properties(inputs["first_stage:wing:panels:root_chord"], inputs["first_stage:wing:panels:tip_chord"], inputs["first_stage:wing:panels:span"],
                                inputs["first_stage:wing:panels:le_sweep"] * (np.pi / 180.0), inputs["first_stage:wing:panels:thickness_to_chord"],
                                inputs["first_stage:wing:panels:le_radius_to_chord"])
        for name, attr, _u, _d in WING_OUTPUTS:
            outputs[f"first_stage:wing:{name}"] = getattr(p, attr)
        if np.real(inputs["first_stage:vertical_tail:root_chord"][0]) <= 0.0 or np.real(inputs["first_stage:vertical_tail:span"][0]) <= 0.0:
            raise om.AnalysisError("vertical tail root chord and span must be > 0")
        vt = vertical_tail_properties(inputs["first_stage:vertical_tail:root_chord"][0], inputs["first_stage:vertical_tail:tip_chord"][0],
                                      inputs["first_stage:vertical_tail:span"][0], inputs["first_stage:vertical_tail:le_sweep"][0] * (np.pi / 180.0))
        for name, _u in TAIL_OUTPUTS:
            outputs[f"first_stage:vertical_tail:{name}"] = vt[name]
