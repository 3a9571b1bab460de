"""`tsto uq CASE`: run the uncertainty study of a fixed design and write its results.

:func:`run_uq` builds the sample (:func:`.sampling.make_uq_plan`), writes it as a DOE case
file ``OUT/uq_plan.toml`` (the case with a ``[doe]`` list: one factor per parameter, one case
per row) and runs it with :func:`tsto_mdo.drivers.doe.run_doe` into ``OUT/doe/`` -- so the
records, the resume after a kill (the same command finishes a study), ``--procs`` MPI ranks
and the progress bar are the DOE's own. The records are then judged
(:func:`.analysis.judge`) and summarised into ``uq_summary.json``, ``uq_samples.csv``,
``uq_report.md`` and the plots of :mod:`tsto_mdo.reporting.uq_plots`.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..case import CaseConfig, dump_case, load_case, with_overrides
from ..drivers.doe_plan import DoeError, case_id, config_hash
from ..outdir import atomic_write, atomic_write_text, output_lock
from . import analysis, distributions
from .sampling import UqPlan, make_uq_plan

PLAN_FILE = "uq_plan.toml"


@dataclasses.dataclass
class UqResult:
    summary: dict
    summary_path: Path
    report_path: Path
    samples_path: Path
    plots: list[Path]


def plan_config(config: CaseConfig, plan: UqPlan) -> CaseConfig:
    """``config`` with its [doe] table replaced by the study's rows (generator "list")."""
    doe = {"generator": "list", "each_case": "evaluate", "outputs": list(analysis.UQ_OUTPUTS),
           "factors": [{"name": n} for n in plan.names],
           "cases": [{"label": lab, "values": [float(v) for v in row]}
                     for lab, row in zip(plan.labels, plan.values)]}
    return with_overrides(config, {"doe": doe})


def _write_plan(config: CaseConfig, plan: UqPlan, out: Path) -> Path:
    path = out / PLAN_FILE
    text = dump_case(plan_config(config, plan),
                     header=f"UQ plan of {config.source or config.case.name} (written by `tsto uq`; "
                            "re-running the command resumes it)")
    if not path.is_file() or path.read_text() != text:
        atomic_write_text(path, text)
    return path


def _row_ids(plan_cfg: CaseConfig, plan: UqPlan) -> list[str]:
    """The DOE case id of every row (:func:`tsto_mdo.drivers.doe_plan.case_id`, as make_plan)."""
    base = config_hash(plan_cfg)
    return [case_id(OrderedDict(zip(plan.names, (float(v) for v in row))), base) for row in plan.values]


def run_uq(path_or_config, out_dir, *, procs: int = 1, fresh: bool = False, limit: int | None = None,
           progress: bool = True, plots: bool = True, hostfile: str | None = None,
           one_at_a_time: bool = True) -> UqResult:
    """Run (or resume) the study of the case's ``[[uncertainty.parameters]]``; see the module
    (``one_at_a_time``: also run each parameter at its 5th / 95th percentile alone)."""
    from ..drivers.doe import run_doe
    t0 = time.perf_counter()
    config = path_or_config if isinstance(path_or_config, CaseConfig) else load_case(path_or_config)
    if not config.uncertainty.parameters:
        raise DoeError("uncertainty.parameters: a study needs at least one [[uncertainty.parameters]] "
                       "entry (name, distribution and its parameters)")
    plan = make_uq_plan(config, one_at_a_time)
    out = Path(out_dir)
    with output_lock(out, f"tsto uq {config.source or config.case.name}"):
        plan_path = _write_plan(config, plan, out)
        plan_cfg = load_case(plan_path)
        doe = run_doe(plan_path, out / "doe", procs=procs, fresh=fresh, hostfile=hostfile, limit=limit,
                      progress=progress, plots=False)
        by_id = {r["case_id"]: r for r in doe.rows()}
        rows = [by_id.get(cid, {"status": "missing"}) for cid in _row_ids(plan_cfg, plan)]
        summary = summarise(config, plan, rows)
        summary["cost"] = {"wall_time_s": time.perf_counter() - t0, "runs_now": doe.ran,
                           "doe_wall_time_s": doe.wall_time_s,
                           "per_run_s": doe.wall_time_s / doe.ran if doe.ran else None,
                           "procs": procs}
        samples_path = write_samples(out / "uq_samples.csv", plan, rows, config)
        figures = []
        if plots:
            from ..reporting.uq_plots import plot_uq
            figures = plot_uq(summary, plan, rows, config, out / "plots")
        summary["files"] = {"plan": PLAN_FILE, "records": "doe/records", "samples": samples_path.name,
                            "plots": [str(p.relative_to(out)) for p in figures]}
        summary_path = atomic_write_text(out / "uq_summary.json", json.dumps(_plain(summary), indent=1) + "\n")
        report_path = atomic_write_text(out / "uq_report.md", report(summary))
    return UqResult(summary, summary_path, report_path, samples_path, figures)


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None  # JSON has no NaN
    if isinstance(x, np.integer):
        return int(x)
    return x


def _column(rows, key) -> np.ndarray:
    return np.array([float(r.get(key, math.nan)) if r.get("status") == "ok" else math.nan for r in rows])


def summarise(config: CaseConfig, plan: UqPlan, rows: list[dict]) -> dict:
    """The study's statistics from its rows (one DOE row per plan row, plan order)."""
    level = config.uncertainty.confidence_level
    judged = [analysis.judge(r, config) for r in rows]
    ok = np.array([s for s, _ in judged])
    # rows not run yet (--limit, an interrupted study) are no result: left out, and counted
    prob_rows = np.array([i for i in plan.probability_rows() if rows[i].get("status", "missing") != "missing"],
                         dtype=int)
    failed_by = {}
    for i in prob_rows:
        for name in judged[i][1]:
            key = name if not name.startswith("analysis") else "analysis failed"
            failed_by[key] = failed_by.get(key, 0) + 1
    status = [r.get("status", "missing") for r in rows]
    summary = {
        "case": config.case.name, "source": config.source, "method": plan.method,
        "base_samples": plan.base_samples, "seed": config.uncertainty.seed,
        "runs": {"planned": len(rows), "ok": status.count("ok"), "failed": status.count("failed"),
                 "missing": status.count("missing")},
        "parameters": [_param_entry(p, plan.nominal[j]) for j, p in enumerate(config.uncertainty.parameters)],
        "success": {**analysis.probability(ok[prob_rows], level), "failed_requirements": failed_by,
                    "nominal_design_succeeds": bool(ok[0]),
                    "definition": "every row of the run summary's constraints passes (back on the runway, "
                                  "orbit reached, floors and the case's limits); a failed analysis counts as "
                                  "a failure"},
        "outputs": {}, "one_at_a_time": {}, "sobol": None,
    }
    for key, fails in analysis.UQ_OUTPUTS.items():
        col = _column(rows, key)
        summary["outputs"][key] = {"nominal": col[0], **analysis.output_statistics(col[prob_rows], fails)}
        if not plan.one_at_a_time:
            continue
        summary["one_at_a_time"][key] = {
            n: {"low_value": plan.values[lo, j], "high_value": plan.values[hi, j],
                "at_low": col[lo], "at_high": col[hi]}
            for j, n in enumerate(plan.names) for lo, hi in [plan.oat_rows(j)]}
    if plan.method == "sobol":
        summary["sobol"] = _sobol(rows, plan, level, config.uncertainty.seed, ok)
    return summary


def _param_entry(p, nominal: float) -> dict:
    lo, hi = distributions.percentiles(p)
    return {"name": p.name, "distribution": distributions.describe(p), "nominal": float(nominal),
            "mean": distributions.mean(p), "p05": lo, "p95": hi}


SUCCESS = "success"  # the Sobol "output" of the success indicator (1 = success, 0 = not)


def _sobol(rows, plan: UqPlan, level: float, seed: int, ok: np.ndarray) -> dict:
    """Indices per output; an output with failed or missing sample rows has none (the
    estimator needs every row of the Saltelli blocks), with the count said. The success
    indicator is defined on every run that ran (a failed analysis is 0), so its indices --
    which parameters decide success -- exist whenever every row has run. ``half``: the same
    indices from the first N/2 base points, and whether those at N lie in their intervals."""
    sel = plan.sample_rows()
    out = {}
    missing = np.array([rows[i].get("status", "missing") == "missing" for i in sel])
    indicator = np.where(missing, np.nan, ok[sel].astype(float))
    for key, y in [*((k, _column(rows, k)[sel]) for k in analysis.UQ_OUTPUTS), (SUCCESS, indicator)]:
        bad = int(np.sum(~np.isfinite(y)))
        if bad:
            out[key] = {"indices": None, "reason": f"{bad} of {y.size} sample runs failed or are missing"}
        elif np.ptp(y) == 0.0:
            out[key] = {"indices": None, "reason": f"the same value ({y[0]:g}) in every sample run"}
        else:
            idx = analysis.sobol_indices(y, plan.names, level, seed)
            out[key] = {"indices": idx, "half": analysis.sobol_halving(y, plan.names, level, seed, idx)}
    return out


def write_samples(path: Path, plan: UqPlan, rows: list[dict], config) -> Path:
    """uq_samples.csv: label, parameter values, status, success, failed requirements, outputs."""
    cols = ["label", *plan.names, "status", "success", "failed_requirements", *analysis.UQ_OUTPUTS]
    lines = []
    for lab, vals, row in zip(plan.labels, plan.values, rows):
        ok, failed = analysis.judge(row, config)
        rec = {"label": lab, **{n: repr(float(v)) for n, v in zip(plan.names, vals)},
               "status": row.get("status", "missing"), "success": int(ok), "failed_requirements": "; ".join(failed)}
        for key in analysis.UQ_OUTPUTS:
            v = float(row.get(key, math.nan)) if row.get("status") == "ok" else math.nan
            rec[key] = "" if math.isnan(v) else repr(v)
        lines.append(rec)
    with atomic_write(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(lines)
    return path


def report(summary: dict) -> str:
    """uq_report.md: the study in words and tables."""
    from .report import markdown
    return markdown(summary)
