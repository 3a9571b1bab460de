"""Input checks shared by the physics functions (one place for the positive-value rule)."""
from __future__ import annotations

import numpy as np


def require_in_range(name, value, lo=0.0, hi=np.inf, *, error=ValueError, allowed: str | None = None):
    """``value`` (scalar or array; the real part of a complex-step value) finite and in
    (lo, hi]; else ``error`` naming ``name``, the value and what is allowed."""
    v = np.real(np.asarray(value))
    if np.any(~np.isfinite(v)) or np.any(v <= lo) or np.any(v > hi):
        what = allowed or (f"finite and > {lo:g}" if hi == np.inf else f"in ({lo:g}, {hi:g}]")
        raise error(f"{name} = {value!r}: must be {what}")
    return value


def require_positive(name, value, *, error=ValueError):
    """``value`` finite and > 0 (scalar or array); returns it unchanged."""
    return require_in_range(name, value, 0.0, np.inf, error=error)
