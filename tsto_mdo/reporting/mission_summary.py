"""Contract 2 summary of a mission run, and its printed report.

Everything is read from the run problem; pieces that a failure left uncomputed are
simply missing (the summary then carries an ``error`` key).
"""
from __future__ import annotations

import math

from ..groups.mission import LIMITS, mission_results
from .summary import format_stage_columns, format_table, vehicle_report


def reentry_floor_binds(config, margin: float | None = None) -> bool:
    """Whether the re-entry floor margin is one of the design's requirements: the case limits
    the return's load factor or sets a floor, or the dive went below the runway (a negative
    margin, flown on through the virtual terrain, is a failed requirement in any case)."""
    ree = config.trajectory.reentry
    return bool(ree.max_load_factor > 0 or ree.floor_altitude_km > 0
                or (margin is not None and margin < 0.0))


def constraint_table(summary: dict, config) -> list[dict]:
    """Constraint margins with pass/fail: back on the runway, orbit reached, case limits."""
    rows = []
    ret, us = summary.get("return", {}), summary.get("upper_stage", {})
    if "downrange_at_landing_km" in ret:
        v = ret["downrange_at_landing_km"]
        rows.append({"name": "downrange at landing [km] <= 0", "value": v, "limit": 0.0,
                     "margin": -v, "passed": v <= 0.0})
    if "propellant_remaining_kg" in us:
        v = us["propellant_remaining_kg"]
        rows.append({"name": "upper-stage propellant remaining [kg] >= 0", "value": v, "limit": 0.0,
                     "margin": v, "passed": bool(v >= 0.0 and us.get("orbit", {}).get("reached", False))})
    if "coast_floor_margin_km" in us and config.upper_stage.guidance != "steps":
        v = us["coast_floor_margin_km"]  # steps: >= 0 or the analysis fails, no row
        rows.append({"name": "upper-stage coast-floor margin [km] >= 0", "value": v, "limit": 0.0,
                     "margin": v, "passed": v >= -1e-6})
    if "reentry_floor_margin_km" in ret and reentry_floor_binds(config, ret["reentry_floor_margin_km"]):
        v = ret["reentry_floor_margin_km"]
        rows.append({"name": "re-entry floor margin [km] >= 0", "value": v, "limit": 0.0,
                     "margin": v, "passed": v >= 0.0})
    for name, attr in LIMITS:
        limit = getattr(config.limits, attr)
        if limit > 0 and name in ret:  # limit names are keys of the return object
            v = ret[name]
            rows.append({"name": f"{name} <= {limit:g}", "value": v, "limit": limit,
                         "margin": limit - v, "passed": v <= limit})
    return rows


def mission_summary(prob, config, *, error: str | None = None, wall_time: float | None = None) -> dict:
    """Every key of Contract 2 (DESIGN.md) that the run computed."""
    from ..drivers.aero_tables import aero_summary
    from ..groups.vehicle import vehicle_summary

    summary: dict = {"case": config.case.name}
    try:
        veh = vehicle_summary(prob, config)
        summary.update({k: v for k, v in veh.items() if k != "case"})
    except Exception as exc:  # the vehicle itself failed
        error = error or str(exc)

    table, fs, us = mission_results(prob)
    if table is not None:
        summary["aero"] = aero_summary(table)

    if fs is not None:
        s = fs.staging
        summary["staging"] = {"time_s": s.time, "altitude_km": s.altitude / 1e3, "velocity_m_s": s.velocity,
                              "flight_path_angle_deg": math.degrees(s.flight_path_angle),
                              "downrange_km": s.downrange / 1e3}
        summary.setdefault("first_stage", {})["delta_v_m_s"] = fs.delta_v.as_dict()
        summary["return"] = dict(fs.ret)
        summary["return"]["returns_to_runway"] = bool(fs.ret["returns_to_runway"])
    if us is not None:
        st = summary.setdefault("upper_stage", {})
        st["delta_v_m_s"] = us.delta_v_dict()
        st["orbit"] = us.orbit_dict()
        st["propellant_remaining_kg"] = us.propellant_remaining
        st["ideal_delta_v_m_s"] = us.ideal_delta_v_rocket
        st["burn_durations_s"] = {"burn_1": us.burn1_duration, "coast": us.coast_duration,
                                  "burn_2": us.burn2_duration}
        st["yaw_loss_estimate_m_s"] = us.yaw_loss_estimate
        st["launch_azimuth_deg"] = {"inertial": math.degrees(us.triangle.inertial_azimuth),
                                    "relative": math.degrees(us.triangle.relative_azimuth)}
        st["coast_floor_margin_km"] = us.coast_floor_margin / 1e3
        st["guidance"] = config.upper_stage.guidance
        if us.steering_parameters:  # guidance "optimal": the solved linear-tangent law
            st["steering_law"] = {"pitch_at_staging_deg": math.degrees(us.steering_parameters[0]),
                                  "pitch_300_s_after_staging_deg": math.degrees(us.steering_parameters[1])}
    if "upper_stage" in summary and config.model.size_to_orbit:
        summary["upper_stage"]["sized_to_orbit"] = True
    summary["constraints"] = constraint_table(summary, config)
    summary["feasible"] = bool(summary["constraints"]) and all(r["passed"] for r in summary["constraints"])
    timing = {k: float(v) for k, v in prob.model.timing.items()}
    if wall_time is not None:
        timing["total"] = wall_time
    summary["timing_s"] = timing
    if error:
        summary["error"] = error
    return summary


def mission_report(summary: dict) -> str:
    """The printed summary of ``tsto run``."""
    parts = [vehicle_report(summary)]
    fs, us = summary.get("first_stage", {}), summary.get("upper_stage", {})
    if "delta_v_m_s" in fs or "delta_v_m_s" in us:
        parts.append(format_stage_columns("Delta-V budget [m/s] (Tables 4.2, 4.5)",
                                          fs.get("delta_v_m_s", {}), us.get("delta_v_m_s", {})))
    if "staging" in summary:
        parts.append(format_table("Staging", summary["staging"]))
    if "orbit" in us:
        extra = {k: us[k] for k in ("coast_floor_margin_km", "guidance") if k in us}
        parts.append(format_table("Upper stage orbit", {**us["orbit"],
                                                        "propellant_remaining_kg": us["propellant_remaining_kg"],
                                                        **extra}))
    if "return" in summary:
        parts.append(format_table("Return to the runway", summary["return"]))
    if "aero" in summary:
        parts.append(format_table("Aerodynamics", summary["aero"]))
    if summary.get("constraints"):
        rows = [(f"{'PASS' if r['passed'] else 'FAIL'}  {r['name']}", r["value"]) for r in summary["constraints"]]
        parts.append(format_table("Constraints", rows))
    if "timing_s" in summary:
        parts.append(format_table("Wall time [s]", summary["timing_s"]))
    if summary.get("error"):
        parts.append(f"ANALYSIS FAILED: {summary['error']}")
    return "\n\n".join(parts)
