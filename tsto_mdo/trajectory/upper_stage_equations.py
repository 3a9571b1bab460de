"""The upper stage's equations of motion and steering laws, one copy for every caller.

Plain scalar functions (``register_jitable``): compiled into the upper-stage flight kernel
(:mod:`tsto_mdo.trajectory.upper_stage_kernel`) and called as ordinary Python by the
histories, the guidance law object and the SciPy reference integration of the tests.

State y = [r, theta, V, gamma, m, gravity loss, steering loss, ideal dV] (inertial, in the
orbit plane; see :mod:`tsto_mdo.trajectory.upper_stage_flight`).
"""
from __future__ import annotations

import math

from numba.extending import register_jitable

from ..constants import R_EARTH
from ..environment.gravity import gravity_scalar
from .losses import gravity_loss_rate, steering_loss_rate

T_PITCH = 300.0  # time of the second pitch parameter of the linear-tangent law [s]
SIN_HOLD_MAX = math.sin(math.radians(60.0))  # steering limit of the burn-2 hold [-]


@register_jitable
def upper_stage_rates(y, alpha, thrust, mass_flow, dy):
    """dy/dt into ``dy``: Eq. 3.24, Eq. 3.25 with the centripetal term (V^2/r) cos(gamma)
    (see upper_stage_flight's docstring), dm/dt = -mdot while thrusting, and the loss rates
    of Eq. 3.16-3.18; g of Eq. 3.14."""
    r, v, gam, m = y[0], y[2], y[3], y[4]
    g = gravity_scalar(r - R_EARTH)
    a_t = thrust / m
    sg, cg = math.sin(gam), math.cos(gam)
    dy[0] = v * sg
    dy[1] = v * cg / r
    dy[2] = a_t * math.cos(alpha) - g * sg
    dy[3] = a_t * math.sin(alpha) / v - (g / v - v / r) * cg
    dy[4] = -mass_flow if thrust != 0.0 else 0.0
    dy[5] = gravity_loss_rate(g, gam)
    dy[6] = steering_loss_rate(thrust, alpha, m)
    dy[7] = a_t


@register_jitable
def hold_alpha(r, v, gam, m, thrust):
    """Burn-2 alpha that holds gamma (the gamma equation's right-hand side = 0):
    sin a = m (g - V^2/r) cos(gamma) / T, limited to +-60 deg."""
    s = m * (gravity_scalar(r - R_EARTH) - v * v / r) * math.cos(gam) / thrust
    return math.asin(max(-SIN_HOLD_MAX, min(SIN_HOLD_MAX, s)))


@register_jitable
def linear_tangent_pitch(t, pitch0, pitch1):
    """psi(t) of tan(psi) = tan(psi_0) + (tan(psi_1) - tan(psi_0)) t / T_PITCH [rad]
    (upper_stage_guidance's law, Bryson & Ho sec. 2.7)."""
    u0 = math.tan(pitch0)
    return math.atan(u0 + (math.tan(pitch1) - u0) * t / T_PITCH)


@register_jitable
def linear_tangent_alpha(t, theta, gamma, pitch0, pitch1, theta0):
    """alpha = psi(t) - gamma + (theta - theta_0): the law's pitch from the staging local
    horizontal turned into the local horizontal of the moment [rad]."""
    return linear_tangent_pitch(t, pitch0, pitch1) - gamma + (theta - theta0)
