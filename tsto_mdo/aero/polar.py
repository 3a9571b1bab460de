"""The vortex-lattice back-end interface (thesis section 2.4.1): what a back end returns.

A back end turns an :class:`~tsto_mdo.aero.geometry.AeroGeometry` and a set of subsonic
Mach numbers into the linear potential-flow polar per Mach:

    C_L = C_L0 + C_L_alpha * alpha          (alpha in rad)
    C_Di,P = k * C_L^2                       (potential induced drag, Eq. 2.33)

The back ends (:mod:`tsto_mdo.aero.avl`, :mod:`tsto_mdo.aero.vspaero`) import this module;
:mod:`tsto_mdo.aero.backend` chooses one of them by name.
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
