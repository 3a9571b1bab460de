"""Mass estimating relations of both stages (thesis section 2.3, Eq. 2.17-2.32, Table 2.1).

SI in and out (kg, N, Pa, m, m2, m3, rad). Roskam's Class II fighter relations
(Eq. 2.29-2.32) are evaluated in their own units (lb, ft, ft2, psf) inside the
functions. All functions are vectorised numpy and complex-step safe.

Choices where the thesis is silent (each also documented where it is used):

* Eq. 2.25 (valves, Schlingloff): thrust in N and chamber pressure in bar. With N and
  Pa the baseline valves would weigh 180 t, with kN and bar 0.4 kg; N and bar give
  50 kg for a 531 kN / 120 bar engine, the order of magnitude of real valve sets.
* Eq. 2.20-2.21 take "the tank diameter": the diameter of each tank (its sphere
  diameter when it is a sphere, else the cylinder diameter); the intertank joins the
  two tanks, so it uses the mean of the two tank diameters.
* Eq. 2.22-2.24: one pressurant system per stage filling the total propellant
  volume; the "pressurant tanks" row holds the pressurant tank and its gas (the gas
  is still on board at burn-out).
* Table 2.1 "payload bay" (first stage) has no relation in the thesis: the payload
  adapter relation Eq. 2.28 is applied with the first stage's payload, the whole
  upper stage.
"""
from __future__ import annotations

import numpy as np

from ..constants import FT_TO_M, LB_TO_KG, PSF_TO_PA
from ..registry import FIRST_STAGE_ROWS, UPPER_STAGE_ROWS  # Table 2.1 rows, the summary keys
from .checks import require_positive

# Gas constant [J/(kg K)] and ratio of specific heats of the pressurant gases (Eq. 2.22)
PRESSURANT_GASES = {
    "helium": (2077.1, 5.0 / 3.0),
    "nitrogen": (296.8, 1.4),
}

# Eq. 2.20 coefficients [kg/m2] of the insulated (cryogenic) propellants; others have none
INSULATION_COEFFICIENTS = {"LOX": 0.9765, "LH2": 1.2695}

_M2_TO_FT2 = 1.0 / FT_TO_M**2
_KG_TO_LB = 1.0 / LB_TO_KG


# ----------------------------------------------------------------- propulsion items
def engine_mass(thrust_vac):
    """Kerosene engine mass [kg] from one engine's vacuum thrust [N], Eq. 2.17 (Zandbergen)."""
    return 1.104e-3 * thrust_vac + 27.702


def thrust_structure_mass(thrust_vac):
    """Thrust structure mass [kg] from the stage's vacuum thrust [N], Eq. 2.18."""
    return 2.55e-4 * thrust_vac


def tank_mass(volume, propellant):
    """Propellant tank mass [kg] from its volume [m3], Eq. 2.19."""
    return (9.09 if propellant == "LH2" else 12.16) * volume


def tank_insulation_mass(length, diameter, propellant):
    """Tank thermal protection [kg], Eq. 2.20 (pi D L + pi D^2 as printed; 0 for storables)."""
    coeff = INSULATION_COEFFICIENTS.get(propellant, 0.0)
    return coeff * (np.pi * diameter * length + np.pi * diameter**2)


def intertank_mass(diameter, stage):
    """Intertank structure [kg] from the tank diameter [m], Eq. 2.21 (``stage`` = "first" | "upper")."""
    if stage == "first":
        return 5.4015 * np.pi * diameter**2 * (3.2808 * diameter) ** 0.5169
    if stage == "upper":
        return 3.8664 * np.pi * diameter**2 * (3.2808 * diameter) ** 0.6025
    raise ValueError(f"stage must be 'first' or 'upper', got {stage!r}")


def pressurant_gas_mass(tank_volume, tank_pressure, gas_constant, temperature, gamma, storage_pressure):
    """Pressurant mass [kg] that fills the empty tanks at the tank pressure, Eq. 2.22."""
    ratio = tank_pressure / storage_pressure
    if np.any(np.real(np.asarray(ratio)) >= 1.0):
        raise ValueError(f"pressurant storage pressure {storage_pressure!r} Pa must exceed the tank "
                         f"pressure {tank_pressure!r} Pa")
    return tank_volume * tank_pressure / (gas_constant * temperature) * gamma / (1.0 - ratio)


def pressurant_tank_volume(gas_mass, gas_constant, temperature, storage_pressure):
    """Pressurant tank volume [m3], Eq. 2.23."""
    return gas_constant * temperature / storage_pressure * gas_mass


def pressurant_tank_mass(volume):
    """Pressurant tank mass [kg] from its volume [m3], Eq. 2.24."""
    return 115.3 * volume + 3.0


def valve_mass(thrust_vac, chamber_pressure):
    """Valve mass [kg] of one engine, Eq. 2.25 (Schlingloff), F in N and p_c in bar (module note)."""
    return 0.02 * (thrust_vac * (chamber_pressure / 1.0e5) / 1000.0) ** 0.71


def avionics_mass(diameter, length):
    """Avionics mass [kg] from stage diameter and length [m], Eq. 2.26 (Castellini)."""
    return 0.25 * (246.76 + 1.3183 * diameter * length)


def eps_mass(avionics):
    """Electrical power system mass [kg], Eq. 2.27."""
    return 0.3321 * avionics


def payload_adapter_mass(payload_mass):
    """Payload adapter mass [kg] from the payload mass [kg], Eq. 2.28."""
    return 0.00478 * payload_mass**1.013


# ----------------------------------------------------------------- Roskam, fighters (lb, ft)
def wing_mass(takeoff_mass, ultimate_load_factor, thickness_to_chord, le_sweep, taper_ratio,
              aspect_ratio, area):
    """Wing mass [kg], Eq. 2.29 (Roskam Class II, fighters; W_TO in lb, S in ft2)."""
    w_to = takeoff_mass * _KG_TO_LB
    s_ft2 = area * _M2_TO_FT2
    sweep_term = (np.tan(le_sweep) - 2.0 * (1.0 - taper_ratio) / (aspect_ratio * (1.0 + taper_ratio))) ** 2 + 1.0
    w = 3.08 * (ultimate_load_factor * w_to / thickness_to_chord * sweep_term * 1e-6) ** 0.593 \
        * (aspect_ratio * (1.0 + taper_ratio)) ** 0.89 * s_ft2**0.741
    return w * LB_TO_KG


def fuselage_mass(dive_dynamic_pressure, takeoff_mass, length, height):
    """Fuselage mass [kg], Eq. 2.30 (Roskam GD method; q_L in psf, W_TO in lb, l/h)."""
    q_psf = dive_dynamic_pressure / PSF_TO_PA
    w = 11.03 * (q_psf / 100.0) ** 0.245 * (takeoff_mass * _KG_TO_LB / 1000.0) ** 0.98 * (length / height) ** 0.61
    return w * LB_TO_KG


def vertical_tail_mass(takeoff_mass, ultimate_load_factor, area, max_mach_sea_level, tail_arm,
                       rudder_to_tail_area, aspect_ratio, taper_ratio, quarter_chord_sweep):
    """Vertical tail mass [kg], Eq. 2.31 (Roskam GD method; S_v in ft2, l_v in ft)."""
    require_positive("wing-tail quarter-chord distance l_v", tail_arm)
    w_to = takeoff_mass * _KG_TO_LB
    inner = (w_to * ultimate_load_factor) ** 0.363 * (area * _M2_TO_FT2) ** 1.089 \
        * max_mach_sea_level**0.601 * (tail_arm / FT_TO_M) ** -0.726 \
        * (1.0 + rudder_to_tail_area) ** 0.217 * aspect_ratio**0.337 * (1.0 + taper_ratio) ** 0.363 \
        * np.cos(quarter_chord_sweep) ** -0.484
    return 0.19 * inner**1.014 * LB_TO_KG


def landing_gear_mass(takeoff_mass):
    """Landing gear mass [kg], Eq. 2.32 (W_TO in lb)."""
    return 129.1 * (takeoff_mass * _KG_TO_LB / 1000.0) ** 0.66 * LB_TO_KG


# ----------------------------------------------------------------- stage build-ups
def _propulsion_items(*, thrust_vac_per_engine, engine_count, chamber_pressure, fuel_volume,
                      oxidizer_volume, fuel_tank_length, fuel_tank_diameter, oxidizer_tank_length,
                      oxidizer_tank_diameter, fuel, oxidizer, stage, tank_pressure, pressurant_gas,
                      pressurant_temperature, pressurant_pressure, diameter, length):
    """Table 2.1 rows common to both stages (engine to electrical power system)."""
    try:
        r_gas, gamma = PRESSURANT_GASES[pressurant_gas]
    except KeyError:
        raise ValueError(f"pressurant gas must be one of {list(PRESSURANT_GASES)}, got {pressurant_gas!r}") from None
    m_gas = pressurant_gas_mass(fuel_volume + oxidizer_volume, tank_pressure, r_gas, pressurant_temperature,
                                gamma, pressurant_pressure)
    v_pres = pressurant_tank_volume(m_gas, r_gas, pressurant_temperature, pressurant_pressure)
    avionics = avionics_mass(diameter, length)
    return {
        "rocket_engine": engine_count * engine_mass(thrust_vac_per_engine),
        "thrust_structure": thrust_structure_mass(engine_count * thrust_vac_per_engine),
        "fuel_tank": tank_mass(fuel_volume, fuel),
        "oxidizer_tank": tank_mass(oxidizer_volume, oxidizer),
        "tank_thermal_protection": tank_insulation_mass(fuel_tank_length, fuel_tank_diameter, fuel)
        + tank_insulation_mass(oxidizer_tank_length, oxidizer_tank_diameter, oxidizer),
        "intertank_structure": intertank_mass(0.5 * (fuel_tank_diameter + oxidizer_tank_diameter), stage),
        "pressurant_tanks": pressurant_tank_mass(v_pres) + m_gas,
        "valves": engine_count * valve_mass(thrust_vac_per_engine, chamber_pressure),
        "avionics": avionics,
        "electrical_power_system": eps_mass(avionics),
    }


def upper_stage_breakdown(*, payload_mass, dry_mass_factor=1.0, **propulsion):
    """Upper-stage dry-mass breakdown [kg] by Table 2.1 rows, and the dry mass.

    ``propulsion`` are the keyword arguments of the shared rows (thrust, tanks,
    pressurant, stage diameter and length). Each row is multiplied by the dry-mass
    uncertainty factor of section 4.4.1, so the rows sum to the dry mass.
    Returns ``(rows, dry_mass)``.
    """
    rows = _propulsion_items(stage="upper", **propulsion)
    rows["payload_adapter"] = payload_adapter_mass(payload_mass)
    rows = {k: dry_mass_factor * rows[k] for k in UPPER_STAGE_ROWS}
    return rows, sum(rows.values())


def first_stage_breakdown(*, takeoff_mass, upper_stage_mass, wing, vertical_tail, fuselage_height,
                          ultimate_load_factor, dive_dynamic_pressure, max_mach_sea_level,
                          dry_mass_factor=1.0, **propulsion):
    """First-stage dry-mass breakdown [kg] by Table 2.1 rows, and the dry mass.

    ``wing``: dict with area, aspect_ratio, taper_ratio, le_sweep [rad], thickness_to_chord.
    ``vertical_tail``: dict with area, aspect_ratio, taper_ratio, quarter_chord_sweep [rad],
    rudder_to_tail_area, tail_arm [m] of one fin, and optionally ``count`` identical fins
    (Eq. 2.31 per fin, times the count). The airframe rows depend on ``takeoff_mass``,
    which contains the dry mass (the cycle of Fig. 2.6, closed by the caller).
    Returns ``(rows, dry_mass)``.
    """
    require_positive("take-off mass", takeoff_mass)
    rows = _propulsion_items(stage="first", **propulsion)
    rows["payload_bay"] = payload_adapter_mass(upper_stage_mass)
    rows["fuselage"] = fuselage_mass(dive_dynamic_pressure, takeoff_mass, propulsion["length"], fuselage_height)
    rows["wing"] = wing_mass(takeoff_mass, ultimate_load_factor, wing["thickness_to_chord"], wing["le_sweep"],
                             wing["taper_ratio"], wing["aspect_ratio"], wing["area"])
    rows["vertical_tail"] = vertical_tail.get("count", 1) * vertical_tail_mass(
        takeoff_mass, ultimate_load_factor, vertical_tail["area"], max_mach_sea_level, vertical_tail["tail_arm"],
        vertical_tail["rudder_to_tail_area"], vertical_tail["aspect_ratio"], vertical_tail["taper_ratio"],
        vertical_tail["quarter_chord_sweep"])
    rows["landing_gear"] = landing_gear_mass(takeoff_mass)
    rows = {k: dry_mass_factor * rows[k] for k in FIRST_STAGE_ROWS}
    return rows, sum(rows.values())
