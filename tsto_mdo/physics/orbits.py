"""Orbit geometry for the upper stage (thesis section 3.2, Eq. 3.20-3.23, Fig. 3.7).

Frames and symbols (the thesis is loose about them; this module is not):

* Earth-fixed (rotating) frame: the first-stage trajectory is flown in it (non-rotating
  Earth model of section 3.1), so the staging speed ``V_rel`` and flight-path angle
  ``gamma_rel`` are relative to the ground. The ground track heads along the
  *relative* launch azimuth ``beta_rel``.
* Inertial frame (Earth-centred, non-rotating): the upper stage flies in it, in the
  plane of the target orbit; ``V``, ``gamma`` are inertial. The target orbit plane
  crosses the staging site heading along the *inertial* launch azimuth ``beta_i``
  (Eq. 3.23).
* Azimuths are measured from local north, positive towards east; the local tangent
  plane at the site has unit vectors north and east. The Earth-rotation velocity
  ``V_E`` (Eq. 3.22) points east.

Fig. 3.7 (velocity triangle in the local tangent plane): the inertial orbital velocity
``V_O,i`` (along ``beta_i``) is the sum of the Earth-relative velocity the launcher must
deliver and ``V_E``; the direction of ``V_O,i - V_E`` is the relative azimuth
``beta_rel`` along which the first stage flies.

Angles in rad, lengths in m, speeds in m/s unless a name says otherwise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from ..constants import G0, J2_EARTH, MU_EARTH, OMEGA_EARTH, OMEGA_SSO, R_EARTH

# Gravitational parameter of the Eq. 3.14 field g = g0 (R_E / r)^2 that the trajectories
# integrate; osculating elements must use the same mu as the equations of motion or a
# circular orbit would not stay circular. It is 0.14 % below MU_EARTH.
MU_EQ314 = G0 * R_EARTH ** 2


def sso_inclination(altitude, r_earth: float = R_EARTH, mu: float = MU_EARTH,
                    j2: float = J2_EARTH, precession_rate: float = OMEGA_SSO):
    """Sun-synchronous inclination [rad] of a circular orbit at ``altitude`` [m].

    Eq. 3.20 with the nodal precession rate set to the Sun's mean motion (360 deg per
    tropical year) and the orbit angular velocity of Eq. 3.21, solved for cos i:
    cos i = -omega_p a^2 / (1.5 R_E^2 J2 omega_O), a = R_E + h. Vectorised.
    """
    h = np.asarray(altitude, float)
    if np.any(h <= -r_earth):
        raise ValueError(f"orbit altitude {h} m must be above the Earth's centre (> {-r_earth} m)")
    a = r_earth + h
    omega_orbit = np.sqrt(mu / a ** 3)  # Eq. 3.21
    cos_i = -precession_rate * a ** 2 / (1.5 * r_earth ** 2 * j2 * omega_orbit)  # Eq. 3.20
    if np.any(np.abs(cos_i) > 1.0):
        raise ValueError(f"no sun-synchronous orbit exists at altitude {h / 1e3} km "
                         "(|cos i| > 1; circular SSOs exist below about 5970 km)")
    i = np.arccos(cos_i)
    return float(i) if i.ndim == 0 else i


def earth_rotation_velocity(latitude, r_earth: float = R_EARTH, omega: float = OMEGA_EARTH):
    """Eastward speed of the ground at ``latitude`` [rad], V_E = omega_E R_E cos(lat) (Eq. 3.22)."""
    lat = np.asarray(latitude, float)
    if np.any(np.abs(lat) > 0.5 * np.pi + 1e-12):
        raise ValueError(f"latitude {np.degrees(lat)} deg outside the allowed range [-90, 90] deg")
    v = omega * r_earth * np.cos(lat)
    return float(v) if v.ndim == 0 else v


def inertial_launch_azimuth(inclination, latitude, northbound: bool = True):
    """Inertial launch azimuth beta_i [rad from north, east positive]: sin beta = cos i / cos lat (Eq. 3.23).

    ``northbound`` picks the solution in [-90, 90] deg; otherwise pi - beta (southbound pass).
    An orbit with |cos i| > |cos lat| does not pass over the site: a clear error.
    """
    inc = np.asarray(inclination, float)
    lat = np.asarray(latitude, float)
    ratio = np.cos(inc) / np.cos(lat)
    if np.any(np.abs(ratio) > 1.0 + 1e-12):
        raise ValueError(
            f"inclination {np.degrees(inc)} deg cannot be reached directly from latitude "
            f"{np.degrees(lat)} deg: Eq. 3.23 needs |cos i / cos lat| <= 1, i.e. an inclination "
            f"in [|lat|, 180 - |lat|] deg (here |cos i / cos lat| = {np.abs(ratio)})")
    beta = np.arcsin(np.clip(ratio, -1.0, 1.0))
    if not northbound:
        beta = np.pi - beta
    return float(beta) if beta.ndim == 0 else beta


@dataclass(frozen=True)
class VelocityTriangle:
    """Fig. 3.7 at the launch site for a target circular orbit (all in the local tangent plane)."""
    earth_rotation_velocity: float  # V_E, eastward [m/s] (Eq. 3.22)
    inertial_azimuth: float  # beta_i [rad] (Eq. 3.23)
    relative_azimuth: float  # beta_rel [rad]: direction of V_O,i - V_E, flown by the first stage
    orbital_velocity: float  # |V_O,i|, inertial circular speed at the target [m/s]
    relative_orbital_velocity: float  # |V_O,i - V_E|: Earth-relative speed of the orbit [m/s]


def velocity_triangle(orbit_altitude: float, inclination: float, latitude: float,
                      mu: float = MU_EQ314, r_earth: float = R_EARTH,
                      northbound: bool = True) -> VelocityTriangle:
    """Velocity triangle of Fig. 3.7: V_O,i = V_rel + V_E with V_O,i along beta_i (Eq. 3.22-3.23)."""
    v_e = earth_rotation_velocity(latitude, r_earth)
    beta_i = inertial_launch_azimuth(inclination, latitude, northbound)
    v_o = math.sqrt(mu / (r_earth + orbit_altitude))
    north, east = v_o * math.cos(beta_i), v_o * math.sin(beta_i) - v_e
    return VelocityTriangle(v_e, beta_i, math.atan2(east, north), v_o, math.hypot(north, east))


@dataclass(frozen=True)
class InPlaneState:
    """Inertial state of the upper stage in the target orbit plane."""
    radius: float  # r [m] from the Earth's centre
    range_angle: float  # theta [rad] along the orbit plane from the launch site
    velocity: float  # inertial speed in the plane [m/s]
    flight_path_angle: float  # inertial gamma [rad] above the local horizontal
    cross_track_velocity: float = 0.0  # inertial velocity normal to the plane [m/s], see below


def staging_to_inertial(altitude: float, velocity: float, flight_path_angle: float,
                        downrange: float, triangle: VelocityTriangle,
                        r_earth: float = R_EARTH) -> InPlaneState:
    """Earth-relative staging state -> inertial in-plane initial state of the upper stage (Fig. 3.7).

    The staging velocity is Earth-relative, its horizontal part V cos(gamma) along the
    relative azimuth beta_rel; adding V_E (east) gives the inertial velocity, whose
    horizontal part is resolved along the target-plane azimuth beta_i (in-plane) and
    normal to it (cross-track). The vertical part V sin(gamma) is frame-independent.

    The cross-track part is returned but not flown: the thesis's planar model removes it
    implicitly (the relative azimuth is chosen so that the *orbital* velocity lies in
    the plane). Nulling it with a small thrust yaw over the burns costs about
    v_c^2 / (2 dV) (see :func:`yaw_loss_estimate`). The staging downrange (tens of km)
    only sets the initial range angle; its effect on latitude in Eq. 3.22 is neglected.
    """
    if velocity <= 0.0:
        raise ValueError(f"staging velocity {velocity} m/s must be > 0")
    v_h = velocity * math.cos(flight_path_angle)
    north = v_h * math.cos(triangle.relative_azimuth)
    east = v_h * math.sin(triangle.relative_azimuth) + triangle.earth_rotation_velocity
    sb, cb = math.sin(triangle.inertial_azimuth), math.cos(triangle.inertial_azimuth)
    along = north * cb + east * sb
    cross = -north * sb + east * cb
    up = velocity * math.sin(flight_path_angle)
    return InPlaneState(radius=r_earth + altitude, range_angle=downrange / r_earth,
                        velocity=math.hypot(along, up), flight_path_angle=math.atan2(up, along),
                        cross_track_velocity=cross)


def yaw_loss_estimate(cross_track_velocity, ideal_delta_v):
    """Steering cost [m/s] of nulling a cross-track velocity with a constant small yaw.

    A yaw psi held over a burn of ideal increment dV gives dV sin(psi) = v_c across the
    plane and costs dV (1 - cos psi) ~ v_c^2 / (2 dV) in the plane (Eq. 3.18 with psi).
    """
    vc = np.asarray(cross_track_velocity, float)
    dv = np.asarray(ideal_delta_v, float)
    psi = np.arcsin(np.clip(vc / dv, -1.0, 1.0))
    out = dv * (1.0 - np.cos(psi))
    return float(out) if out.ndim == 0 else out


def apsides(radius, velocity, flight_path_angle, mu: float = MU_EQ314):
    """Osculating apogee and perigee radii [m] of a planar state (r, V, gamma).

    Two-body: h = r V cos(gamma), p = h^2/mu, e = |(p/r - 1, h V sin(gamma)/mu)| (the
    components e cos(nu), e sin(nu); equal to sqrt(1 + 2 eps h^2/mu^2) without its
    cancellation near e = 0); r_p = p/(1+e), r_a = p/(1-e) (inf for e >= 1). Vectorised.
    """
    r = np.asarray(radius, float)
    v = np.asarray(velocity, float)
    g = np.asarray(flight_path_angle, float)
    h = r * v * np.cos(g)
    p = h * h / mu
    e = np.hypot(p / r - 1.0, h * v * np.sin(g) / mu)  # (e cos nu, e sin nu): no cancellation
    r_p = p / (1.0 + e)
    with np.errstate(divide="ignore"):
        r_a = np.where(e < 1.0, p / np.maximum(1.0 - e, 1e-300), np.inf)
    if r_p.ndim == 0:
        return float(r_a), float(r_p)
    return r_a, r_p


def apsides_scalar(r: float, v: float, gamma: float, mu: float = MU_EQ314) -> tuple[float, float]:
    """Scalar fast path of :func:`apsides` for event functions."""
    h = r * v * math.cos(gamma)
    p = h * h / mu
    e = math.hypot(p / r - 1.0, h * v * math.sin(gamma) / mu)
    return (p / (1.0 - e) if e < 1.0 else math.inf), p / (1.0 + e)


@register_jitable  # compiled into the upper-stage flight kernel too
def apsis_crossing(r: float, v: float, gamma: float, r_target: float, mu: float = MU_EQ314) -> float:
    """F = (2 eps r_t^2 + 2 mu r_t - h^2) / (mu r_t): >= 0 iff r_t lies between perigee and apogee.

    The apsides are the roots of 2 eps r^2 + 2 mu r - h^2 = 0, so F is a polynomial in the
    state (smooth also for hyperbolic states) whose zero marks an apsis passing r_t; used
    as the "apogee reaches the target" event.
    """
    h = r * v * math.cos(gamma)
    eps = 0.5 * v * v - mu / r
    return (2.0 * eps * r_target * r_target + 2.0 * mu * r_target - h * h) / (mu * r_target)


def hohmann_delta_v(r1: float, r2: float, mu: float = MU_EQ314) -> tuple[float, float]:
    """Impulses [m/s] of a Hohmann transfer between circular orbits r1 -> r2."""
    a = 0.5 * (r1 + r2)
    dv1 = math.sqrt(mu / r1) * (math.sqrt(r2 / a) - 1.0)
    dv2 = math.sqrt(mu / r2) * (1.0 - math.sqrt(r1 / a))
    return dv1, dv2
