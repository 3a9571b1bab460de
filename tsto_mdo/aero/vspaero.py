"""OpenVSP / VSPAERO as the vortex-lattice back end (the thesis's own tool, section 2.4.1).

Used only when OpenVSP's Python API (module ``openvsp``) is importable: it is not on
PyPI, it ships with the OpenVSP distribution (https://openvsp.org/download.php) in
``python/`` — install it with ``pip install <OpenVSP>/python/openvsp`` (plus its
``openvsp_config`` / ``utilities`` packages) into the same environment. Without it,
selecting ``backend = "vspaero"`` raises :class:`VSPAeroUnavailable` saying so.

Same interface as :class:`tsto_mdo.aero.avl.AVLBackend`: per Mach, C_L0, C_L_alpha and
k from a three-point alpha sweep (VSPAERO's potential-flow C_L is linear in alpha; k
from the Trefftz-plane induced drag C_Di = k C_L^2). Geometry: a WING of the same
panels (one XSec segment per panel, root on the centreline, LE sweep per segment) and
a FUSELAGE of the BodyShape's length and diameter; VSPAERO's VLM treats the fuselage
as thin lifting surfaces (the thesis's set-up, Fig. 2.8).
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from .polar import VLMPolar, check_subsonic_mach
from .geometry import AeroGeometry

INSTALL_HINT = (
    "the 'vspaero' aero back end needs OpenVSP's Python API (module 'openvsp'), which is "
    "not on PyPI: download OpenVSP from https://openvsp.org/download.php and install its "
    "Python packages into this environment, e.g. `pip install <OpenVSP>/python/openvsp "
    "<OpenVSP>/python/openvsp_config`; or use backend = \"avl\" (the default)")


class VSPAeroUnavailable(ImportError):
    """OpenVSP's Python API is not installed."""


def _import_openvsp():
    try:
        import openvsp as vsp  # noqa: PLC0415
    except ImportError as exc:
        raise VSPAeroUnavailable(INSTALL_HINT) from exc
    return vsp


class VSPAeroBackend:
    name = "vspaero"
    _ALPHAS_DEG = (0.0, 2.0, 4.0)

    def __init__(self, wake_iterations: int = 3):
        self.vsp = _import_openvsp()
        self.wake_iterations = int(wake_iterations)
        self._cache: dict = {}

    def _build(self, geom: AeroGeometry):
        vsp = self.vsp
        vsp.ClearVSPModel()
        pf = geom.planform
        wing = vsp.AddGeom("WING", "")
        n = np.atleast_1d(geom.root_chords).size
        for _ in range(n - 1):
            vsp.InsertXSec(wing, 1, vsp.XS_FOUR_SERIES)
        for i in range(n):  # XSec i+1 is the outboard end of panel i
            xs = f"XSec_{i + 1}"
            vsp.SetDriverGroup(wing, i + 1, vsp.SPAN_WSECT_DRIVER, vsp.ROOTC_WSECT_DRIVER,
                               vsp.TIPC_WSECT_DRIVER)
            vsp.SetParmVal(wing, "Span", xs, 0.5 * float(geom.spans[i]))
            vsp.SetParmVal(wing, "Root_Chord", xs, float(geom.root_chords[i]))
            vsp.SetParmVal(wing, "Tip_Chord", xs, float(geom.tip_chords[i]))
            vsp.SetParmVal(wing, "Sweep", xs, float(np.degrees(geom.le_sweeps[i])))
            vsp.SetParmVal(wing, "Sweep_Location", xs, 0.0)
            vsp.SetParmVal(wing, "ThickChord", f"XSecCurve_{i}", float(geom.thickness_to_chord[i]))
        body = geom.body
        vsp.SetParmVal(wing, "X_Rel_Location", "XForm", body.length - pf.root_chord)
        fus = vsp.AddGeom("FUSELAGE", "")
        vsp.SetParmVal(fus, "Length", "Design", body.length)
        for k in range(vsp.GetNumXSec(vsp.GetXSecSurf(fus, 0))):
            xsec = vsp.GetXSec(vsp.GetXSecSurf(fus, 0), k)
            if 0 < k:
                vsp.SetXSecWidthHeight(xsec, body.diameter, body.diameter)
        vsp.Update()
        return wing

    def _sweep(self, geom: AeroGeometry, mach: float):
        vsp = self.vsp
        pf = geom.planform
        vsp.SetAnalysisInputDefaults("VSPAEROComputeGeometry")
        vsp.ExecAnalysis("VSPAEROComputeGeometry")
        a = "VSPAEROSweep"
        vsp.SetAnalysisInputDefaults(a)
        vsp.SetDoubleAnalysisInput(a, "Sref", [pf.area])
        vsp.SetDoubleAnalysisInput(a, "bref", [pf.span])
        vsp.SetDoubleAnalysisInput(a, "cref", [pf.mac])
        vsp.SetIntAnalysisInput(a, "RefFlag", [0])  # manual reference values
        vsp.SetDoubleAnalysisInput(a, "AlphaStart", [self._ALPHAS_DEG[0]])
        vsp.SetDoubleAnalysisInput(a, "AlphaEnd", [self._ALPHAS_DEG[-1]])
        vsp.SetIntAnalysisInput(a, "AlphaNpts", [len(self._ALPHAS_DEG)])
        vsp.SetDoubleAnalysisInput(a, "MachStart", [mach])
        vsp.SetIntAnalysisInput(a, "MachNpts", [1])
        vsp.SetIntAnalysisInput(a, "WakeNumIter", [self.wake_iterations])
        vsp.ExecAnalysis(a)
        rid = vsp.FindLatestResultsID("VSPAERO_Polar")
        if not rid:
            raise om.AnalysisError(f"VSPAERO produced no polar at Mach {mach}")
        cl = np.asarray(vsp.GetDoubleResults(rid, "CLtot"), float)
        cdi = np.asarray(vsp.GetDoubleResults(rid, "CDi"), float)
        alpha = np.radians(np.asarray(vsp.GetDoubleResults(rid, "Alpha"), float))
        cla, cl0 = np.polyfit(alpha, cl, 1)
        k = np.polyfit(cl**2, cdi, 1)[0]
        if not (np.isfinite(cla) and cla > 0 and np.isfinite(k) and k > 0):
            raise om.AnalysisError(f"VSPAERO returned a non-physical polar at Mach {mach}")
        return cl0, cla, k

    def polar(self, geom: AeroGeometry, mach) -> VLMPolar:
        from .avl import validate_geometry  # same validation as AVL

        m = check_subsonic_mach(mach)
        validate_geometry(geom)
        key = geom.fingerprint("vspaero", self.wake_iterations)
        out = np.empty((m.size, 3))
        built = False
        for i, mi in enumerate(m):
            if (key, float(mi)) not in self._cache:
                if not built:
                    self._build(geom)
                    built = True
                self._cache[(key, float(mi))] = self._sweep(geom, float(mi))
            out[i] = self._cache[(key, float(mi))]
        return VLMPolar(mach=m, cl0=out[:, 0], cl_alpha=out[:, 1], k_induced=out[:, 2],
                        s_ref=geom.planform.area, info={"backend": "vspaero"})
