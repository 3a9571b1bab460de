"""Single-case drivers: vehicle sizing, aerodynamic tables, the whole mission.

Usable two ways: ``tsto run CASE`` (or ``python -m tsto_mdo.cli run CASE``) and
``run_case(path_or_config)`` from a user's script (returns a :class:`Result`). The command
line lives in :mod:`tsto_mdo.cli` only, so that the drivers never import it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..case import CaseConfig, load_case
from ..reporting.summary import vehicle_report, write_summary


@dataclass
class Result:
    summary: dict
    report: str
    summary_path: Path | None = None
    problem: Any = None
    error: str | None = None
    extra: dict = field(default_factory=dict)


def _config(path_or_config) -> CaseConfig:
    return path_or_config if isinstance(path_or_config, CaseConfig) else load_case(path_or_config)


def run_vehicle(path_or_config, out_dir: str | Path | None = None) -> Result:
    """The vehicle model alone (propulsion, geometry, mass loop): the summary's vehicle keys."""
    import openmdao.api as om

    from ..components.geometry import PlacementError
    from ..groups.vehicle import build_vehicle_problem, vehicle_summary
    config = _config(path_or_config)
    t0 = time.perf_counter()
    prob = build_vehicle_problem(config)
    error = None
    try:
        prob.run_model()
        _check_lattice(prob, config)  # as `tsto run` finds it: the same verdict on the airframe
    except PlacementError as exc:
        raise _case_error(exc, config) from None
    except (om.AnalysisError, RuntimeError) as exc:  # as run_case: recorded, not raised
        error = _failure(exc, prob)
    summary = {**vehicle_summary(prob, config), "case": config.case.name}
    summary.setdefault("timing_s", {})["vehicle"] = time.perf_counter() - t0
    if error:
        summary["error"] = error
    result = Result(summary=summary, report=vehicle_report(summary), problem=prob, error=error)
    if out_dir is not None:
        result.summary_path = write_summary(summary, out_dir)
    return result


def run_aero(path_or_config, out_dir: str | Path | None = None) -> Result:
    """The aerodynamic tables of a case: CSV, polar plots, the summary's aero keys."""
    import openmdao.api as om

    from ..case import CaseError
    from ..components.geometry import PlacementError
    from .aero_tables import aero_for_case
    config = _config(path_or_config)
    t0 = time.perf_counter()
    try:
        table, summary_aero, report = aero_for_case(config, out_dir)
        error = None
    except CaseError:
        raise
    except PlacementError as exc:
        raise _case_error(exc, config) from None
    except (om.AnalysisError, RuntimeError, ValueError) as exc:  # e.g. a geometry with no exposed wing
        table, summary_aero, error = None, {}, _failure(exc)
        report = f"tsto-mdo aero: {config.case.name}: the tables could not be built"
    summary = {"case": config.case.name, "aero": summary_aero,
               "timing_s": {"aero": time.perf_counter() - t0}}
    if error:
        summary["error"] = error
    result = Result(summary=summary, report=report, extra={"table": table}, error=error)
    if out_dir is not None:
        result.summary_path = write_summary(summary, out_dir)
    return result


def run_case(path_or_config, out_dir: str | Path | None = None, *, plots: bool = True, comm=None) -> Result:
    """The whole mission of a case (vehicle, aero, both trajectories): summary, plots, SQLite.

    An analysis failure does not raise: ``Result.error`` holds the reason and the summary
    everything computed up to the failure (and an ``error`` key).
    """
    import openmdao.api as om

    from ..components.geometry import PlacementError
    from ..groups.mission import build_mission_problem
    from ..reporting.mission_summary import mission_report, mission_summary
    config = _config(path_or_config)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    record = out / "cases.sql" if (out is not None and config.solver.record) else None
    t0 = time.perf_counter()
    prob = build_mission_problem(config, recorder_path=record, comm=comm)
    error = None
    try:
        prob.run_model()
    except PlacementError as exc:
        if record is not None:  # a refused case leaves no recording behind
            prob.cleanup()
            record.unlink(missing_ok=True)
        raise _case_error(exc, config) from None
    except (om.AnalysisError, RuntimeError) as exc:
        error = _failure(exc, prob)
    wall = time.perf_counter() - t0
    summary = mission_summary(prob, config, error=error, wall_time=wall)
    if record is not None:
        if error is None:
            prob.record("final")
        prob.cleanup()
    result = Result(summary=summary, report=mission_report(summary), problem=prob, error=error)
    if out is not None:
        result.summary_path = write_summary(summary, out)
        if plots:
            from ..reporting.mission_plots import plot_mission
            result.extra["plots"] = plot_mission(prob, config, out)
    return result


def _check_lattice(prob, config: CaseConfig) -> None:
    """The aerodynamics' own check of the airframe (tsto_mdo.aero.avl.validate_geometry) on the
    vehicle just sized, so that `tsto vehicle` refuses what `tsto run` would; PlacementError,
    as the aerodynamics component raises it."""
    from ..aero.avl import LatticeGeometryError, validate_geometry
    from ..aero.geometry import aero_geometry_from_case
    from ..components.geometry import PlacementError
    from ..groups.vehicle import vehicle_body_shape
    try:
        validate_geometry(aero_geometry_from_case(config, vehicle_body_shape(prob)))
    except LatticeGeometryError as exc:
        raise PlacementError(f"the vortex lattice cannot take this airframe: {exc}") from exc


def _case_error(exc: Exception, config: CaseConfig):
    """The case's own design puts a part off its fuselage: a case-file error (exit 2), found
    once the vehicle model has sized the fuselage, before anything flies."""
    from ..case import CaseError
    reason = getattr(exc, "reason", str(exc))
    return CaseError(f"{config.source}: {reason}" if config.source else reason)


def _failure(exc: Exception, prob=None) -> str:
    """The reason of an analysis failure (a solver's non-convergence names its type; the
    mass loop's says which mass grows)."""
    import openmdao.api as om
    msg = str(exc) if isinstance(exc, om.AnalysisError) else f"{type(exc).__name__}: {exc}"
    if prob is not None and "mass_loop' failed to converge" in msg:
        from ..groups.vehicle import mass_loop_divergence
        msg = f"{msg.rstrip('.')}; {mass_loop_divergence(prob)}"
    return msg


def write_n2(path_or_config, out_dir: str | Path) -> Path:
    import openmdao.api as om
    from ..groups.mission import build_mission_problem
    config = _config(path_or_config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prob = build_mission_problem(config)
    path = out / "n2.html"
    om.n2(prob, outfile=str(path), show_browser=False)
    return path

