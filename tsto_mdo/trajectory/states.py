"""States handed between the trajectory segments and stages (SI units)."""
from __future__ import annotations

from dataclasses import dataclass

from ..physics.propulsion import StageThrust  # noqa: F401  (re-exported: the stages' thrust law)


@dataclass(frozen=True)
class StagingState:
    """First-stage state at upper-stage release, in the Earth-fixed (rotating) frame.

    velocity and flight_path_angle are relative to the ground; downrange is along the
    ground track from the runway; altitude above the launch-site reference sphere.
    """
    time: float  # [s] since brake release
    altitude: float  # [m]
    velocity: float  # [m/s]
    flight_path_angle: float  # [rad]
    downrange: float  # [m]
