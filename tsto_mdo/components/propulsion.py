"""OpenMDAO wrapper of the propulsion model (thesis section 2.1, Eq. 2.1-2.8).

Partials: CEA (Tc, M_m, gamma as functions of mixture ratio and chamber pressure) is a
black box differentiated by central finite differences on the cached CEA call; the
rest of the chain (Eq. 2.3-2.8) is differentiated by complex step through
:func:`tsto_mdo.physics.propulsion.nozzle_performance`.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case import Engine
from ..physics import propulsion as prop
from .case_io import add_case_input, case_choices

# (output name, key in nozzle_performance, scale by engine count?)
_OUTPUTS = (
    ("thrust_vac", "thrust_vac", True),
    ("thrust_sl", "thrust_sl", True),
    ("isp_vac", "isp_vac", False),
    ("isp_sl", "isp_sl", False),
    ("exit_area", "exit_area", True),
    ("throat_area", "throat_area", False),
    ("expansion_ratio", "expansion_ratio", False),
    ("exit_pressure", "exit_pressure", False),
)
# Sparsity: A_e depends on De only, A_t not on De; Ae/At and p_e (Eq. 2.5-2.6) not on zeta_F
# (it scales the thrust alone, Eq. 2.8); the rest on every input.
_NOZZLE_FLOW = ["mixture_ratio", "chamber_pressure", "mass_flow_per_engine", "exit_diameter"]
_WRT = {"exit_area": ["exit_diameter"],
        "throat_area": ["mixture_ratio", "chamber_pressure", "mass_flow_per_engine"],
        "expansion_ratio": _NOZZLE_FLOW, "exit_pressure": _NOZZLE_FLOW}
_CS_STEP = 1e-30
_FD_REL_STEP = 1e-4  # relative step on O/F and pc for the CEA black box


class PropulsionComp(om.ExplicitComponent):
    """Engine performance of one stage. Inputs are the case keys ``<stage>.engine.*``
    (``first_stage:engine:mixture_ratio`` ...), outputs ``<stage>:thrust_vac`` ... (the
    summary keys' names, tsto_mdo.names)."""

    def initialize(self):
        self.options.declare("stage", values=("first_stage", "upper_stage"))
        self.options.declare("fuel", default="RP-1", values=case_choices(Engine, "fuel"), desc="<stage>.engine.fuel")
        self.options.declare("oxidizer", default="H2O2", values=case_choices(Engine, "oxidizer"),
                             desc="<stage>.engine.oxidizer")
        # the propellant's grade, as the fuel and oxidizer: the geometry's oxidizer density is
        # the same grade's (components.geometry.stage_densities)
        self.options.declare("oxidizer_concentration", types=float, default=0.9, lower=0.5, upper=1.0,
                             desc="<stage>.engine.oxidizer_concentration: H2O2 mass fraction (ignored for LOX)")
        self.options.declare("engine_count", types=int, default=1, lower=1, desc="<stage>.engine.count")

    @staticmethod
    def case_options(engine: Engine) -> dict:
        """The options of a stage's ``[<stage>.engine]`` (the groups build the component with them)."""
        return {"fuel": engine.fuel, "oxidizer": engine.oxidizer,
                "oxidizer_concentration": float(engine.oxidizer_concentration), "engine_count": engine.count}

    def setup(self):
        st, e = self.options["stage"], Engine()  # the schema's defaults: a component used alone
        # short label -> variable name (the labels index _WRT and the partials below)
        self._in_names = {
            "mixture_ratio": add_case_input(self, f"{st}.engine.mixture_ratio", e.mixture_ratio,
                                            desc="O/F by mass"),
            "chamber_pressure": add_case_input(self, f"{st}.engine.chamber_pressure_MPa",
                                               e.chamber_pressure_MPa * 1e6, units="Pa"),
            "mass_flow_per_engine": add_case_input(self, f"{st}.engine.mass_flow_kg_s", e.mass_flow_kg_s,
                                                   desc="per engine"),
            "exit_diameter": add_case_input(self, f"{st}.engine.exit_diameter_m", e.exit_diameter_m,
                                            desc="per engine"),
            # an input (not an option), so that `tsto uq` and sweeps set it on one problem
            "quality_factor": add_case_input(self, f"{st}.engine.thrust_quality_factor",
                                             e.thrust_quality_factor, desc="zeta_F, Eq. 2.8"),
        }
        self._out_names = {name: f"{st}:{name}" for name in (*(o[0] for o in _OUTPUTS), "mass_flow", "quality_factor")}
        o = self._out_names
        self.add_output(o["thrust_vac"], 1e5, units="N", ref=1e5, desc="all engines, incl. zeta_F")
        self.add_output(o["thrust_sl"], 1e5, units="N", ref=1e5, desc="all engines, incl. zeta_F")
        self.add_output(o["isp_vac"], 300.0, units="s", ref=300.0)
        self.add_output(o["isp_sl"], 250.0, units="s", ref=300.0)
        self.add_output(o["mass_flow"], 100.0, units="kg/s", desc="all engines")
        self.add_output(o["exit_area"], 0.5, units="m**2", desc="all engines")
        self.add_output(o["throat_area"], 0.01, units="m**2", ref=0.01, desc="per engine")
        self.add_output(o["expansion_ratio"], 20.0, desc="Ae/At")
        self.add_output(o["exit_pressure"], 5e4, units="Pa", ref=1e4)
        self.add_output(o["quality_factor"], e.thrust_quality_factor, desc="zeta_F, Eq. 2.8")
        every = ["mixture_ratio", "chamber_pressure", "mass_flow_per_engine", "exit_diameter", "quality_factor"]
        for name, _, _ in _OUTPUTS:
            self.declare_partials(o[name], [self._in_names[w] for w in _WRT.get(name, every)])
        self.declare_partials(o["mass_flow"], self._in_names["mass_flow_per_engine"],
                              val=float(self.options["engine_count"]))
        self.declare_partials(o["quality_factor"], self._in_names["quality_factor"], val=1.0)

    def _read(self, inputs):
        """(O/F, pc, mdot per engine, De, zeta_F) from the inputs."""
        return tuple(float(inputs[self._in_names[k]][0]) for k in
                     ("mixture_ratio", "chamber_pressure", "mass_flow_per_engine", "exit_diameter",
                      "quality_factor"))

    # ------------------------------------------------------------------ helpers
    def _combustion(self, mr, pc):
        o = self.options
        try:
            c = prop.combustion_properties(o["fuel"], o["oxidizer"], o["oxidizer_concentration"], mr, pc)
        except (prop.PropulsionInputError, prop.CombustionError) as exc:
            raise om.AnalysisError(f"{self.pathname}: {exc}") from None
        return np.array([c.chamber_temperature, c.molar_mass, c.gamma])

    def _nozzle(self, thermo, pc, mdot, d_e, zeta):
        try:
            return prop.nozzle_performance(thermo[0], thermo[1], thermo[2], pc, mdot, d_e, zeta)
        except prop.PropulsionInputError as exc:
            raise om.AnalysisError(f"{self.pathname}: {exc}") from None

    def _values(self, thermo, pc, mdot, d_e, zeta):
        r = self._nozzle(thermo, pc, mdot, d_e, zeta)
        n = self.options["engine_count"]
        return np.array([r[key] * (n if total else 1) for _, key, total in _OUTPUTS])

    # ------------------------------------------------------------------ OpenMDAO API
    def compute(self, inputs, outputs):
        mr, pc, mdot, d_e, zeta = self._read(inputs)
        vals = self._values(self._combustion(mr, pc), pc, mdot, d_e, zeta)
        for (name, _, _), v in zip(_OUTPUTS, vals):
            outputs[self._out_names[name]] = v
        outputs[self._out_names["mass_flow"]] = self.options["engine_count"] * mdot
        outputs[self._out_names["quality_factor"]] = zeta

    def compute_partials(self, inputs, partials):
        mr, pc, mdot, d_e, zeta = self._read(inputs)
        thermo = self._combustion(mr, pc)
        # CEA black box: central differences of (Tc, M, gamma) in O/F and pc.
        h_mr, h_pc = _FD_REL_STEP * mr, _FD_REL_STEP * pc
        d_thermo_d_mr = (self._combustion(mr + h_mr, pc) - self._combustion(mr - h_mr, pc)) / (2 * h_mr)
        d_thermo_d_pc = (self._combustion(mr, pc + h_pc) - self._combustion(mr, pc - h_pc)) / (2 * h_pc)
        # Complex step through Eq. 2.3-2.8 w.r.t. (Tc, M, gamma, pc, mdot, De, zeta_F).
        base = np.array([thermo[0], thermo[1], thermo[2], pc, mdot, d_e, zeta], dtype=complex)
        jac = np.empty((len(_OUTPUTS), 7))
        for j in range(7):
            z = base.copy()
            z[j] += 1j * _CS_STEP
            jac[:, j] = self._values(z[:3], z[3], z[4], z[5], z[6]).imag / _CS_STEP
        d_mr = jac[:, :3] @ d_thermo_d_mr
        d_pc = jac[:, :3] @ d_thermo_d_pc + jac[:, 3]
        columns = {"mixture_ratio": d_mr, "chamber_pressure": d_pc,
                   "mass_flow_per_engine": jac[:, 4], "exit_diameter": jac[:, 5], "quality_factor": jac[:, 6]}
        every = list(columns)
        for i, (name, _, _) in enumerate(_OUTPUTS):
            for wrt in _WRT.get(name, every):
                partials[self._out_names[name], self._in_names[wrt]] = columns[wrt][i]
