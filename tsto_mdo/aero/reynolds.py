"""The reference Reynolds number of the friction build-up and of the VSPAERO runs.

Its own module, below both :mod:`tsto_mdo.aero.subsonic` and :mod:`tsto_mdo.aero.vspaero`
(the subsonic model picks the back end, the VSPAERO back end needs the reference
condition): neither imports the other for it.
"""
from __future__ import annotations

import numpy as np

from ..environment.atmosphere import atmosphere

DEFAULT_REFERENCE_ALTITUDE_M = 10_000.0
REYNOLDS_MIN_MACH = 0.1  # speed floor of the reference Reynolds number


def reference_reynolds_per_m(mach, altitude_m=DEFAULT_REFERENCE_ALTITUDE_M):
    """Re per metre at the reference condition: rho a max(M, 0.1) / mu at ``altitude_m``."""
    atm = atmosphere(np.asarray(altitude_m, float))
    return atm.rho * atm.a * np.maximum(np.asarray(mach, float), REYNOLDS_MIN_MACH) / atm.mu
