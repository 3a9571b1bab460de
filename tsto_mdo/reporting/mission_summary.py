"""The run summary of a mission run (docs/summary_json.md), and its printed report.

Everything is read from the run problem; pieces that a failure left uncomputed are
simply missing (the summary then carries an ``error`` key).
"""
from __future__ import annotations

import os
from pathlib import Path

from .. import names, registry
from ..groups.mission import DISCIPLINES
from ..groups.vehicle import vehicle_summary
from ..registry import (COAST_FLOOR_MARGIN, DOWNRANGE_AT_LANDING, LIMITS, MAX_LOAD_FACTOR, PROPELLANT_REMAINING,
                        REENTRY_FLOOR_MARGIN, REQUIREMENTS)
from .summary import format_stage_columns, format_table, vehicle_report


def reentry_floor_binds(config, margin: float | None = None) -> bool:
    """Whether the re-entry floor margin is one of the design's requirements: the case limits
    the return's load factor or sets a floor, or the dive went below the runway (a negative
    margin, flown on through the virtual terrain, is a failed requirement in any case)."""
    ree = config.trajectory.reentry
    return bool(ree.max_load_factor > 0 or ree.floor_altitude_km > 0
                or (margin is not None and margin < 0.0))


# How closely the load-limited return holds its cap: the load is interpolated linearly between
# the aero table's alpha nodes (tests/test_load_limit.py asserts 1e-3 relative; measured
# <= 6.2e-5 on the baseline at 1-15 g). A peak within it is the cap held, not exceeded.
LOAD_LIMIT_RTOL = 1e-3
# the name of its row, which tsto_mdo.drivers.close counts as binding only when it fails
LOAD_LIMITED_RETURN = "(load-limited)"


def load_limit_row(ret: dict, n_cap: float) -> dict:
    """The row of ``trajectory.reentry.max_load_factor``: the flight's peak load factor (the
    ascent's pull-up included: the cap is the load the structure is sized for) against it."""
    v = ret["max_load_factor"]
    return {"name": f"peak load factor [g] <= {n_cap:g} {LOAD_LIMITED_RETURN}", "value": v, "limit": n_cap,
            "margin": n_cap - v, "passed": v <= n_cap * (1.0 + LOAD_LIMIT_RTOL)}


def _row(req: registry.Requirement, value: float, passed: bool | None = None) -> dict:
    """The constraint row of a mission requirement (tsto_mdo.registry.REQUIREMENTS)."""
    bound = req.upper if req.upper is not None else req.lower
    margin = bound - value if req.upper is not None else value - bound
    return {"name": req.row_name, "value": value, "limit": bound, "margin": margin,
            "passed": bool(margin >= 0.0) if passed is None else passed}


def constraint_table(summary: dict, config) -> list[dict]:
    """Constraint margins with pass/fail: back on the runway, orbit reached, the re-entry floor
    and the load cap of a load-limited return, every ``[limits]`` entry that is set."""
    rows = []
    ret, us = summary.get("return", {}), summary.get("upper_stage", {})
    leaf = lambda key: key.split(".", 1)[1]  # noqa: E731  (the key within its section object)
    if leaf(DOWNRANGE_AT_LANDING) in ret:
        rows.append(_row(REQUIREMENTS[DOWNRANGE_AT_LANDING], ret[leaf(DOWNRANGE_AT_LANDING)]))
    if leaf(PROPELLANT_REMAINING) in us:
        v = us[leaf(PROPELLANT_REMAINING)]
        rows.append(_row(REQUIREMENTS[PROPELLANT_REMAINING], v,
                         bool(v >= 0.0 and us.get("orbit", {}).get("reached", False))))
    if leaf(COAST_FLOOR_MARGIN) in us:  # < 0: the coast fell below the floor (orbit not reached)
        v = us[leaf(COAST_FLOOR_MARGIN)]
        rows.append(_row(REQUIREMENTS[COAST_FLOOR_MARGIN], v, v >= -1e-6))
    margin = ret.get(leaf(REENTRY_FLOOR_MARGIN))
    if margin is not None and reentry_floor_binds(config, margin):
        rows.append(_row(REQUIREMENTS[REENTRY_FLOOR_MARGIN], margin))
    n_cap = config.trajectory.reentry.max_load_factor
    if n_cap > 0 and leaf(MAX_LOAD_FACTOR) in ret:
        rows.append(load_limit_row(ret, n_cap))
    for key, attr in LIMITS:
        limit, name = getattr(config.limits, attr), leaf(key)
        if limit > 0 and name in ret:  # limited outputs are keys of the return object
            v = ret[name]
            rows.append({"name": f"{name} <= {limit:g}", "value": v, "limit": limit,
                         "margin": limit - v, "passed": v <= limit})
    return rows


# Summary keys (docs/summary_json.md) of the flight, from the registry (tsto_mdo.registry), each read
# from the output its entry names; the steering law's only with guidance "optimal"
AERO_KEYS = registry.summary_keys("aero")
FIRST_STAGE_FLIGHT_KEYS = registry.summary_keys("first_stage_trajectory")
UPPER_STAGE_KEYS = registry.summary_keys("upper_stage_trajectory")
STEERING_LAW_KEYS = tuple(q.key for q in registry.STEERING_LAW)
FLIGHT_KEYS = AERO_KEYS + FIRST_STAGE_FLIGHT_KEYS + UPPER_STAGE_KEYS + STEERING_LAW_KEYS


# The summary keys each discipline computes, in the model's execution order
# (tsto_mdo.groups.mission.DISCIPLINES): a DOE drops those of a failed discipline and of the
# ones after it, which hold a previous case's values
KEYS_BY_DISCIPLINE = {d: registry.summary_keys(d) for d in DISCIPLINES}


FLAGS = tuple(q.key for q in registry.SUMMARY if q.flag)  # 0/1 outputs, booleans in the summary


def _read_computed(prob, keys, discipline: str) -> dict:
    """{key: value} of the keys a discipline computed in the last run; {} if it did not run."""
    if not prob.model.ran(discipline):
        return {}
    values = {k: names.read(prob, k) for k in keys}
    return {k: bool(v > 0.5) if k in FLAGS else v for k, v in values.items()}


def mission_summary(prob, config, *, error: str | None = None, wall_time: float | None = None) -> dict:
    """Every summary key (docs/summary_json.md) that the run computed, read from the model's outputs."""

    summary: dict = {"case": config.case.name}
    try:
        veh = vehicle_summary(prob, config)
        summary.update({k: v for k, v in veh.items() if k != "case"})
    except Exception as exc:  # the vehicle itself failed
        error = error or str(exc)

    flat = _read_computed(prob, AERO_KEYS, "aero")
    flat.update(_read_computed(prob, FIRST_STAGE_FLIGHT_KEYS, "first_stage_trajectory"))
    us_keys = UPPER_STAGE_KEYS + (STEERING_LAW_KEYS if config.upper_stage.guidance == "optimal" else ())
    flat.update(_read_computed(prob, us_keys, "upper_stage_trajectory"))
    for section, values in names.nest(flat).items():
        summary.setdefault(section, {}).update(values)
    if "orbit" in summary.get("upper_stage", {}):
        summary["upper_stage"]["guidance"] = config.upper_stage.guidance
        if config.solver.size_to_orbit:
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


def _shown_path(case_file: str) -> str:
    """``case_file`` as the user would type it: relative to the working folder if inside it."""
    try:
        rel = os.path.relpath(case_file)
    except ValueError:  # another drive (Windows)
        return case_file
    return case_file if rel.startswith("..") else Path(rel).as_posix()


def _failed_requirement(row: dict) -> str:
    """A failed constraint row of :func:`constraint_table` in a few words with its value."""
    name = row["name"]
    if name == REQUIREMENTS[PROPELLANT_REMAINING].row_name and row["value"] >= 0.0:
        return "orbit not reached"  # propellant left, but the coast fell below the floor
    if name == REQUIREMENTS[COAST_FLOOR_MARGIN].row_name:
        return f"orbit not reached (coast-floor margin {row['value']:+.1f} km)"
    label, _, unit = name.partition(" [")
    unit = unit.split("]", 1)[0]
    if row["limit"] == 0.0 and unit:
        return f"{label} {row['value']:+.1f} {unit}"
    return f"{name.split(' <=')[0]} {row['value']:.4g} (limit {row['limit']:g})"


def closure_verdict(summary: dict, config=None) -> str:
    """One line: whether the run's design closes (back on the runway, in orbit, every limit
    met: every row of ``summary["constraints"]`` passed) and, if not, the command that closes
    it (``config``: the case as run, for its file name; without it the command says CASE)."""
    command = "tsto close " + (_shown_path(config.source) if config is not None and config.source else "CASE")
    if config is not None and any(d.name.startswith("upper_stage.steering")
                                  for d in config.optimize.design_variables):
        command += " --guidance steps"  # its own design variables are alpha steps (drivers/close.py)
    if summary.get("error"):
        return "Not analysed: the run failed (the reason is above), so whether the design closes is unknown."
    rows = summary.get("constraints") or []
    failed = [r for r in rows if not r["passed"]]
    if rows and not failed:
        return (f"Closed: back on the runway and in orbit, every limit met. `{command}` finds the "
                "least upper-stage propellant fraction that still closes.")
    what = [_failed_requirement(r) for r in failed]
    if any(w.startswith("orbit not reached (") for w in what):  # the floor row says why
        what = [w for w in what if w != "orbit not reached"]
    what = "; ".join(dict.fromkeys(what)) or "no requirement evaluated"
    return f"Not closed: {what}. To close it: {command}"


def mission_report(summary: dict) -> str:
    """The printed summary of ``tsto run`` (which ends it with :func:`closure_verdict`)."""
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
