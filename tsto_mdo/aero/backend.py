"""Vortex-lattice back-end interface (thesis section 2.4.1, Fig. 2.9: "VSPAERO" column).

A back end turns an :class:`~tsto_mdo.aero.geometry.AeroGeometry` and a set of subsonic
Mach numbers into the linear potential-flow polar per Mach:

    C_L = C_L0 + C_L_alpha * alpha          (alpha in rad)
    C_Di,P = k * C_L^2                       (potential induced drag, Eq. 2.33)

The vortex-lattice lift is linear in alpha, so a few solves per Mach give the whole
polar; no back end runs one solve per table cell. Back ends: ``"avl"`` (optvl, the
default, :mod:`tsto_mdo.aero.avl`) and ``"vspaero"`` (OpenVSP, :mod:`tsto_mdo.aero.vspaero`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .geometry import AeroGeometry


@dataclass(frozen=True)
class VLMPolar:
    """Per-Mach potential-flow coefficients on the wing reference area S_ref."""
    mach: np.ndarray  # (nM,)
    cl0: np.ndarray  # (nM,) lift at alpha = 0
    cl_alpha: np.ndarray  # (nM,) [1/rad]
    k_induced: np.ndarray  # (nM,) C_Di,P = k C_L^2
    s_ref: float  # reference area [m^2]
    info: dict = field(default_factory=dict)  # mesh size, timings, back-end notes


@runtime_checkable
class VortexLatticeBackend(Protocol):
    name: str

    def polar(self, geom: AeroGeometry, mach) -> VLMPolar:
        """Potential-flow polar at each Mach number (0 <= M < 1)."""
        ...


def check_subsonic_mach(mach) -> np.ndarray:
    """Mach numbers as a 1-D array, each in [0, 1) (Prandtl-Glauert range)."""
    m = np.atleast_1d(np.asarray(mach, float))
    if m.ndim != 1 or np.any(~np.isfinite(m)) or np.any(m < 0.0) or np.any(m >= 1.0):
        raise ValueError(f"subsonic Mach numbers must lie in [0, 1), got {m}")
    return m


_INSTANCES: dict[tuple, VortexLatticeBackend] = {}


def get_backend(name: str, **options) -> VortexLatticeBackend:
    """The back end called ``name`` ("avl" or "vspaero"); options go to its constructor.

    One instance per (name, options) for the process, so that a back end's own caches
    (solvers, polars per geometry and Mach) live across table builds.
    """
    key = (name, tuple(sorted(options.items())))
    if key in _INSTANCES:
        return _INSTANCES[key]
    if name == "avl":
        from .avl import AVLBackend
        backend = AVLBackend(**options)
    elif name == "vspaero":
        from .vspaero import VSPAeroBackend
        backend = VSPAeroBackend(**options)
    else:
        raise ValueError(f"aero back end {name!r} is unknown; allowed values are 'avl', 'vspaero'")
    _INSTANCES[key] = backend
    return backend
