"""Rocket engine performance by ideal rocket theory (thesis section 2.1, Eq. 2.1-2.8).

Chamber thermochemistry (combustion temperature, mean molar mass, isentropic exponent)
comes from NASA CEA (the ``cea`` package, equilibrium in the chamber, station 0);
everything else follows Eq. 2.1-2.8 with the chamber gamma held constant through the
nozzle, as in the thesis. CEA results are cached per (fuel, oxidizer, concentration,
mixture ratio, chamber pressure), so repeated model evaluations do not call CEA again.

The nozzle functions are vectorised numpy and complex-step safe (the exit-pressure root
is found in real arithmetic and then carried into the complex plane by one Newton step),
so components can differentiate them by complex step. SI units throughout.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..constants import G0, P_SEA_LEVEL, R_UNIVERSAL
from .checks import require_in_range


class PropulsionInputError(ValueError):
    """An engine input is outside its physical range (the message names it and the range)."""


class CombustionError(RuntimeError):
    """CEA could not produce a converged chamber equilibrium."""


# --------------------------------------------------------------------------- CEA
# Reactant storage temperatures: RP-1 and peroxide/water at 298.15 K (the RP-1 entry
# of thermo.inp is valid 288-308 K); LOX at its normal boiling point 90.17 K, the only
# temperature its thermo.inp entry is defined at.
T_STORABLE = 298.15
T_LOX = 90.17

FUELS = ("RP-1",)
OXIDIZERS = ("H2O2", "LOX")


@dataclass(frozen=True)
class CombustionProperties:
    """Chamber state from CEA (station 0)."""
    chamber_temperature: float  # Tc [K]
    molar_mass: float  # M_m [kg/kmol]
    gamma: float  # isentropic exponent gamma_s in the chamber [-]
    c_star_cea: float  # CEA's own c* [m/s], for cross-checks only


def _check_propellants(fuel: str, oxidizer: str, concentration: float) -> None:
    if fuel not in FUELS:
        raise PropulsionInputError(f"fuel {fuel!r} not supported; allowed: {', '.join(FUELS)}")
    if oxidizer not in OXIDIZERS:
        raise PropulsionInputError(f"oxidizer {oxidizer!r} not supported; allowed: {', '.join(OXIDIZERS)}")
    if oxidizer == "H2O2" and not (0.5 <= concentration <= 1.0):
        raise PropulsionInputError(
            f"oxidizer_concentration = {concentration!r}: H2O2 mass fraction must be in [0.5, 1.0]")


def _reactants(fuel: str, oxidizer: str, concentration: float):
    """CEA species names, temperatures [K], fuel weights, oxidizer weights."""
    if oxidizer == "H2O2":
        # The oxidizer is a peroxide/water solution: O/F counts the water as oxidizer mass.
        names = [fuel, "H2O2(L)", "H2O(L)"]
        temps = [T_STORABLE, T_STORABLE, T_STORABLE]
        fuel_w = [1.0, 0.0, 0.0]
        ox_w = [0.0, concentration, 1.0 - concentration]
    else:
        names = [fuel, "O2(L)"]
        temps = [T_STORABLE, T_LOX]
        fuel_w = [1.0, 0.0]
        ox_w = [0.0, 1.0]
    return names, np.array(temps), np.array(fuel_w), np.array(ox_w)


def _solve_cea(fuel, oxidizer, concentration, mixture_ratio, chamber_pressure, supersonic_area_ratios=None):
    import cea  # imported lazily: only needed on a cache miss

    names, temps, fuel_w, ox_w = _reactants(fuel, oxidizer, concentration)
    reac = cea.Mixture(names)
    prod = cea.Mixture(names, products_from_reactants=True)
    solver = cea.RocketSolver(prod, reactants=reac)
    solution = cea.RocketSolution(solver)
    weights = reac.of_ratio_to_weights(ox_w, fuel_w, mixture_ratio)
    hc = reac.calc_property(cea.ENTHALPY, weights, temps) / cea.R
    kwargs = {"hc": hc, "iac": True}
    if supersonic_area_ratios is not None:
        kwargs["supar"] = list(supersonic_area_ratios)
    solver.solve(solution, weights, chamber_pressure / 1.0e5, **kwargs)  # CEA takes bar
    ok = solution.converged and np.all(np.isfinite(solution.T)) and solution.T[0] > 0.0
    if not ok:
        raise CombustionError(
            f"CEA did not converge for {fuel}/{oxidizer} (H2O2 fraction {concentration}) at "
            f"O/F = {mixture_ratio}, pc = {chamber_pressure / 1e6:.3g} MPa")
    return solution


@functools.lru_cache(maxsize=4096)
def _combustion_cached(fuel, oxidizer, concentration, mixture_ratio, chamber_pressure) -> CombustionProperties:
    sol = _solve_cea(fuel, oxidizer, concentration, mixture_ratio, chamber_pressure)
    return CombustionProperties(chamber_temperature=float(sol.T[0]), molar_mass=float(sol.M[0]),
                                gamma=float(sol.gamma_s[0]), c_star_cea=float(sol.c_star[0]))


def combustion_properties(fuel: str, oxidizer: str, concentration: float, mixture_ratio: float,
                          chamber_pressure: float) -> CombustionProperties:
    """Tc, M_m and gamma_c from NASA CEA for the inputs of Eq. 2.3 (cached).

    ``concentration`` is the H2O2 mass fraction of the peroxide/water oxidizer (ignored
    and normalised to 1 for LOX so it does not split the cache); ``mixture_ratio`` is the
    oxidizer-to-fuel mass ratio; ``chamber_pressure`` in Pa.
    """
    concentration = 1.0 if oxidizer == "LOX" else float(concentration)
    _check_propellants(fuel, oxidizer, concentration)
    _check_positive("mixture_ratio", mixture_ratio, "(0, 30]", hi=30.0)
    _check_positive("chamber_pressure [Pa]", chamber_pressure, "(0.05e6, 50e6]", lo=0.05e6, hi=50e6)
    return _combustion_cached(fuel, oxidizer, concentration, float(mixture_ratio), float(chamber_pressure))


combustion_cache_info = _combustion_cached.cache_info
combustion_cache_clear = _combustion_cached.cache_clear


def cea_vacuum_isp(fuel: str, oxidizer: str, concentration: float, mixture_ratio: float,
                   chamber_pressure: float, expansion_ratio: float) -> float:
    """CEA's own ideal vacuum Isp [s] (shifting equilibrium) at ``expansion_ratio``.

    Not part of the model (the thesis computes Isp by Eq. 2.2-2.7); a cross-check only.
    """
    concentration = 1.0 if oxidizer == "LOX" else float(concentration)
    _check_propellants(fuel, oxidizer, concentration)
    sol = _solve_cea(fuel, oxidizer, concentration, mixture_ratio, chamber_pressure, [expansion_ratio])
    return float(sol.Isp_vacuum[-1]) / G0


# --------------------------------------------------------------------------- Eq. 2.1-2.8
def _check_positive(name, value, allowed, lo=0.0, hi=np.inf):
    require_in_range(name, value, lo, hi, error=PropulsionInputError, allowed=allowed)


def vandenkerckhove(gamma):
    """Vandenkerckhove function Gamma(gamma_c) (Eq. 2.4)."""
    g = np.asarray(gamma)
    return np.sqrt(g * ((1.0 + g) / 2.0) ** ((1.0 + g) / (1.0 - g)))


def characteristic_velocity(chamber_temperature, molar_mass, gamma):
    """c* = sqrt(R* Tc / M_m) / Gamma [m/s] (Eq. 2.3); M_m in kg/kmol."""
    return np.sqrt(R_UNIVERSAL / np.asarray(molar_mass) * chamber_temperature) / vandenkerckhove(gamma)


def throat_area(c_star, mass_flow, chamber_pressure):
    """A_t = c* mdot / p_c [m2] (Eq. 2.5)."""
    return np.asarray(c_star) * mass_flow / chamber_pressure


def area_ratio(pressure_ratio, gamma):
    """Ae/At as a function of pe/pc (Eq. 2.6)."""
    x = np.asarray(pressure_ratio)
    g = np.asarray(gamma)
    return vandenkerckhove(g) / np.sqrt(2.0 * g / (g - 1.0) * x ** (2.0 / g) * (1.0 - x ** ((g - 1.0) / g)))


def _dlog_area_ratio_dlogx(x, g):
    """d ln(Ae/At) / d ln(pe/pc) from Eq. 2.6 (negative on the supersonic branch)."""
    a = (g - 1.0) / g
    xa = x ** a
    return -(1.0 / g) + 0.5 * a * xa / (1.0 - xa)


def exit_pressure_ratio(expansion_ratio, gamma):
    """pe/pc on the supersonic branch of Eq. 2.6 for a given Ae/At (> 1).

    Root of ln f(x) = ln(Ae/At) in ln x, bracketed between ~0 and the throat ratio
    x* = (2/(gamma+1))^(gamma/(gamma-1)) where f = 1: Newton from the small-x
    asymptote, falling back to bisection whenever a step leaves the bracket, to near
    machine precision; vectorised. Complex inputs get one Newton step at the real root
    so the complex-step derivative is exact.
    """
    eps = np.asarray(expansion_ratio)
    g = np.asarray(gamma)
    eps_r, g_r = np.real(eps), np.real(g)
    if np.any(~np.isfinite(eps_r)) or np.any(eps_r <= 1.0):
        raise PropulsionInputError(f"expansion ratio Ae/At = {expansion_ratio!r}: must be > 1 (exit wider than throat)")
    if np.any(~np.isfinite(g_r)) or np.any(g_r <= 1.0) or np.any(g_r >= 2.0):
        raise PropulsionInputError(f"gamma = {gamma!r}: must be in (1, 2)")
    eps_r, g_r = np.broadcast_arrays(eps_r, g_r)
    target = np.log(eps_r)
    hi = (g_r / (g_r - 1.0)) * np.log(2.0 / (g_r + 1.0))  # ln x*: f = 1 < eps
    lo = np.full_like(hi, np.log(1e-300))  # f -> infinity
    # small-x asymptote of Eq. 2.6: f ~ Gamma / sqrt(2g/(g-1)) x^(-1/g)
    lnx = -g_r * (target - np.log(vandenkerckhove(g_r) / np.sqrt(2.0 * g_r / (g_r - 1.0))))
    lnx = np.clip(lnx, lo + 1.0, hi - 1e-9)
    for _ in range(200):
        resid = np.log(area_ratio(np.exp(lnx), g_r)) - target  # decreasing in ln x
        lo = np.where(resid > 0.0, lnx, lo)
        hi = np.where(resid > 0.0, hi, lnx)
        new = lnx - resid / _dlog_area_ratio_dlogx(np.exp(lnx), g_r)
        bad = ~np.isfinite(new) | (new <= lo) | (new >= hi)
        new = np.where(bad, 0.5 * (lo + hi), new)
        done = np.all(np.abs(new - lnx) < 1e-13 * np.maximum(1.0, np.abs(lnx)))
        lnx = new
        if done:
            break
    else:
        raise RuntimeError(f"exit pressure root of Eq. 2.6 did not converge for Ae/At = {expansion_ratio!r}")
    if np.iscomplexobj(eps) or np.iscomplexobj(g):
        # One Newton step in ln x: exact first-order (complex-step) sensitivity.
        x_r = np.exp(lnx)
        lnx = lnx - (np.log(area_ratio(x_r, g)) - np.log(eps)) / _dlog_area_ratio_dlogx(x_r, g_r)
    return np.exp(lnx)


def thrust_coefficient(gamma, pressure_ratio, expansion_ratio, ambient_pressure, chamber_pressure):
    """C_F at ambient pressure p_a (Eq. 2.7)."""
    g = np.asarray(gamma)
    x = np.asarray(pressure_ratio)
    momentum = vandenkerckhove(g) * np.sqrt(2.0 * g / (g - 1.0) * (1.0 - x ** ((g - 1.0) / g)))
    return momentum + (x - np.asarray(ambient_pressure) / chamber_pressure) * expansion_ratio


def specific_impulse(c_f, c_star):
    """Isp = C_F c* / g0 [s] (Eq. 2.2)."""
    return np.asarray(c_f) * c_star / G0


def thrust(mass_flow, isp):
    """F_T = mdot Isp g0 [N] (Eq. 2.1)."""
    return np.asarray(mass_flow) * isp * G0


def quality_factor(actual, ideal):
    """Thrust quality factor zeta_F = F_actual / F_ideal = Isp_actual / Isp_ideal (Eq. 2.8)."""
    return np.asarray(actual) / ideal


def nozzle_performance(chamber_temperature, molar_mass, gamma, chamber_pressure, mass_flow, exit_diameter,
                       quality_factor=0.93, ambient_pressure_sl=P_SEA_LEVEL) -> dict[str, Any]:
    """Eq. 2.1-2.8 chained for one engine (vectorised, complex-step safe).

    Returns a dict of per-engine values: c_star, throat_area, exit_area, expansion_ratio,
    exit_pressure, cf_vac, cf_sl and the quality-corrected (Eq. 2.8) thrust_vac,
    thrust_sl, isp_vac, isp_sl. ``ambient_pressure_sl`` is the "sea-level" pressure.
    """
    _check_positive("mass_flow [kg/s]", mass_flow, "(0, inf)")
    _check_positive("exit_diameter [m]", exit_diameter, "(0, inf)")
    _check_positive("chamber_pressure [Pa]", chamber_pressure, "(0, inf)")
    _check_positive("thrust quality factor", quality_factor, "(0, 1]", hi=1.0)
    c_star = characteristic_velocity(chamber_temperature, molar_mass, gamma)
    a_t = throat_area(c_star, mass_flow, chamber_pressure)
    a_e = np.pi / 4.0 * np.asarray(exit_diameter) ** 2
    eps = a_e / a_t
    x = exit_pressure_ratio(eps, gamma)
    cf_vac = thrust_coefficient(gamma, x, eps, 0.0, chamber_pressure)
    cf_sl = thrust_coefficient(gamma, x, eps, ambient_pressure_sl, chamber_pressure)
    isp_vac = quality_factor * specific_impulse(cf_vac, c_star)
    isp_sl = quality_factor * specific_impulse(cf_sl, c_star)
    return {"c_star": c_star, "throat_area": a_t, "exit_area": a_e, "expansion_ratio": eps,
            "exit_pressure": x * chamber_pressure, "cf_vac": cf_vac, "cf_sl": cf_sl,
            "isp_vac": isp_vac, "isp_sl": isp_sl,
            "thrust_vac": thrust(mass_flow, isp_vac), "thrust_sl": thrust(mass_flow, isp_sl)}


def thrust_at_ambient(thrust_vac, exit_area, ambient_pressure, quality_factor):
    """F(p_a) = zeta_F (F_vac,ideal - p_a A_e) = F_vac - zeta_F A_e p_a (Eq. 2.7 x mdot c*, Eq. 2.8).

    ``thrust_vac`` already includes zeta_F; mdot c* C_F = F_vac,ideal - p_a A_e because
    mdot c* / p_c = A_t (Eq. 2.5) and A_t Ae/At = A_e.
    """
    return np.asarray(thrust_vac) - quality_factor * np.asarray(exit_area) * ambient_pressure


# --------------------------------------------------------------------------- engine level
@dataclass(frozen=True)
class EngineParams:
    """Engine inputs in SI. Give ``exit_diameter`` or ``expansion_ratio`` (then De is derived)."""
    fuel: str
    oxidizer: str
    mixture_ratio: float  # O/F by mass [-]
    chamber_pressure: float  # [Pa]
    mass_flow: float  # per engine [kg/s]
    oxidizer_concentration: float = 1.0  # H2O2 mass fraction (ignored for LOX)
    exit_diameter: float | None = None  # per engine [m]
    expansion_ratio: float | None = None  # Ae/At, alternative to exit_diameter
    count: int = 1
    quality_factor: float = 0.93  # zeta_F, Eq. 2.8; thesis section 2.5.1

    @classmethod
    def from_config(cls, engine) -> "EngineParams":
        """From a :class:`tsto_mdo.case.Engine` (case-file units)."""
        return cls(fuel=engine.fuel, oxidizer=engine.oxidizer, mixture_ratio=engine.mixture_ratio,
                   chamber_pressure=engine.chamber_pressure_MPa * 1e6, mass_flow=engine.mass_flow_kg_s,
                   oxidizer_concentration=engine.oxidizer_concentration, exit_diameter=engine.exit_diameter_m,
                   count=engine.count, quality_factor=engine.thrust_quality_factor)


@dataclass(frozen=True)
class EnginePerformance:
    """Performance of one engine type; ``*_total`` = all ``count`` engines. Thrust/Isp include zeta_F."""
    count: int
    thrust_vac: float  # per engine [N]
    thrust_sl: float  # per engine [N]
    isp_vac: float  # [s]
    isp_sl: float  # [s]
    mass_flow: float  # per engine [kg/s]
    throat_area: float  # per engine [m2]
    exit_area: float  # per engine [m2]
    exit_diameter: float  # per engine [m]
    expansion_ratio: float  # [-]
    exit_pressure: float  # [Pa]
    chamber_pressure: float  # [Pa]
    chamber_temperature: float  # Tc [K]
    molar_mass: float  # [kg/kmol]
    gamma: float  # [-]
    c_star: float  # Eq. 2.3 [m/s]
    quality_factor: float  # zeta_F [-]

    @property
    def thrust_vac_total(self) -> float:
        return self.count * self.thrust_vac

    @property
    def thrust_sl_total(self) -> float:
        return self.count * self.thrust_sl

    @property
    def mass_flow_total(self) -> float:
        return self.count * self.mass_flow

    @property
    def exit_area_total(self) -> float:
        return self.count * self.exit_area

    def thrust_total(self, ambient_pressure):
        """All-engine thrust [N] at ambient pressure [Pa] (see :func:`thrust_at_ambient`)."""
        return thrust_at_ambient(self.thrust_vac_total, self.exit_area_total, ambient_pressure, self.quality_factor)

    def stage_thrust(self) -> StageThrust:
        """The trajectory's thrust model of a stage with these engines."""
        return StageThrust(thrust_vac=self.thrust_vac_total, mass_flow=self.mass_flow_total,
                           exit_area=self.exit_area_total, quality_factor=self.quality_factor)


def engine_performance(engine) -> EnginePerformance:
    """Vacuum and sea-level performance of an engine (Eq. 2.1-2.8 with CEA chamber data).

    ``engine`` is an :class:`EngineParams` or a :class:`tsto_mdo.case.Engine`.
    """
    p = engine if isinstance(engine, EngineParams) else EngineParams.from_config(engine)
    if (p.exit_diameter is None) == (p.expansion_ratio is None):
        raise PropulsionInputError("give exactly one of exit_diameter and expansion_ratio")
    if int(p.count) != p.count or p.count < 1:
        raise PropulsionInputError(f"count = {p.count!r}: must be an integer >= 1")
    _check_positive("mass_flow [kg/s]", p.mass_flow, "(0, inf)")
    comb = combustion_properties(p.fuel, p.oxidizer, p.oxidizer_concentration, p.mixture_ratio, p.chamber_pressure)
    d_e = p.exit_diameter
    if d_e is None:
        if not p.expansion_ratio > 1.0:
            raise PropulsionInputError(f"expansion_ratio = {p.expansion_ratio!r}: must be > 1")
        a_t = throat_area(characteristic_velocity(comb.chamber_temperature, comb.molar_mass, comb.gamma),
                          p.mass_flow, p.chamber_pressure)
        d_e = float(np.sqrt(4.0 * p.expansion_ratio * a_t / np.pi))
    r = nozzle_performance(comb.chamber_temperature, comb.molar_mass, comb.gamma, p.chamber_pressure,
                           p.mass_flow, d_e, p.quality_factor)
    return EnginePerformance(
        count=int(p.count), thrust_vac=float(r["thrust_vac"]), thrust_sl=float(r["thrust_sl"]),
        isp_vac=float(r["isp_vac"]), isp_sl=float(r["isp_sl"]), mass_flow=float(p.mass_flow),
        throat_area=float(r["throat_area"]), exit_area=float(r["exit_area"]), exit_diameter=float(d_e),
        expansion_ratio=float(r["expansion_ratio"]), exit_pressure=float(r["exit_pressure"]),
        chamber_pressure=float(p.chamber_pressure), chamber_temperature=comb.chamber_temperature,
        molar_mass=comb.molar_mass, gamma=comb.gamma, c_star=float(r["c_star"]),
        quality_factor=float(p.quality_factor))


@dataclass(frozen=True)
class StageThrust:
    """Thrust of one stage as a function of ambient pressure (Eq. 2.7 with the quality factor).

    F(p_a) = F_vac - zeta_F * A_e * p_a, constant mass flow (no throttling).
    """
    thrust_vac: float  # all engines [N]
    mass_flow: float  # all engines [kg/s]
    exit_area: float  # all engines [m^2]
    quality_factor: float  # zeta_F [-], already included in thrust_vac

    def thrust(self, p_ambient):
        return self.thrust_vac - self.quality_factor * self.exit_area * p_ambient

    @property
    def isp_vac(self) -> float:
        return self.thrust_vac / (self.mass_flow * G0)
