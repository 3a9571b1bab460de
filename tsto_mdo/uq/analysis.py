"""From the records of a UQ study to its statistics: success, probabilities, Sobol indices.

Success is judged as the run summary judges a design: every row of
:func:`tsto_mdo.reporting.mission_summary.constraint_table` passes (back on the runway, orbit
reached with propellant >= 0 and the coast above its floor, the re-entry floor where it
binds, the case's limits). A sample whose analysis failed is not a success. The probability
is the share of successful independent draws, with Wilson's score interval
(scipy.stats.binomtest); the Sobol indices are SALib's estimators with their bootstrap
intervals (SALib.analyze.sobol).
"""
from __future__ import annotations

import math

import numpy as np

from ..registry import COAST_FLOOR_MARGIN, DOWNRANGE_AT_LANDING, PROPELLANT_REMAINING, REENTRY_FLOOR_MARGIN
from ..reporting.mission_summary import constraint_table

# Outputs of the study: summary key -> the side that fails (for the histograms' shading)
UQ_OUTPUTS = {DOWNRANGE_AT_LANDING: "above", PROPELLANT_REMAINING: "below", COAST_FLOOR_MARGIN: "below",
              REENTRY_FLOOR_MARGIN: "below"}


def nested(flat: dict) -> dict:
    """A flat record (``"upper_stage.orbit.reached": 1.0``) as the summary's nested dict."""
    out: dict = {}
    for key, value in flat.items():
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                break
        else:
            node[parts[-1]] = value
    return out


def judge(row: dict, config) -> tuple[bool, list[str]]:
    """(success, names of the failed requirements) of one DOE row (``status`` and outputs)."""
    if row.get("status") != "ok":
        return False, [f"analysis {row.get('status', 'missing')}: {row.get('message', '')}".strip()]
    rows = constraint_table(nested(row), config)
    failed = [r["name"] for r in rows if not r["passed"]]
    return bool(rows) and not failed, failed


def wilson_interval(successes: int, n: int, level: float) -> tuple[float, float]:
    """Wilson's score interval of a binomial proportion (scipy.stats.binomtest)."""
    if n == 0:
        return float("nan"), float("nan")
    from scipy.stats import binomtest
    ci = binomtest(successes, n).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


def probability(success: np.ndarray, level: float) -> dict:
    """Share of successes among independent draws, with its Wilson interval."""
    k, n = int(np.sum(success)), int(np.size(success))
    lo, hi = wilson_interval(k, n, level)
    return {"count": k, "samples": n, "probability": k / n if n else float("nan"),
            "interval": [lo, hi], "confidence_level": level, "interval_method": "wilson"}


def output_statistics(values: np.ndarray, fails: str) -> dict:
    """Mean, spread, percentiles and the share on the failing side of 0 (finite values only)."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"n": 0}
    bad = v > 0.0 if fails == "above" else v < 0.0
    return {"n": int(v.size), "mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
            "p05": float(np.percentile(v, 5)), "p50": float(np.percentile(v, 50)),
            "p95": float(np.percentile(v, 95)), "failure_share": float(np.mean(bad)), "fails": fails}


def sobol_indices(y: np.ndarray, names, level: float, seed: int, resamples: int = 1000) -> dict:
    """First-order and total Sobol indices of ``y`` (Saltelli rows, in SALib's order) with
    their bootstrap half-widths at ``level``: {name: {S1, S1_conf, ST, ST_conf}}."""
    from SALib.analyze import sobol
    problem = {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}
    res = sobol.analyze(problem, np.asarray(y, float), calc_second_order=False, num_resamples=resamples,
                        conf_level=level, print_to_console=False, seed=seed)
    return {n: {k: float(res[k][j]) for k in ("S1", "S1_conf", "ST", "ST_conf")} for j, n in enumerate(names)}


def sobol_halving(y: np.ndarray, names, level: float, seed: int, full: dict) -> dict | None:
    """The indices of the first half of the Saltelli blocks -- the study at N/2 base points,
    since the scrambled Sobol' sequence of N points begins with that of N/2 -- against
    ``full`` (the indices at N): stable when every full index lies inside the N/2 estimate's
    bootstrap interval. None below 4 base points."""
    d = len(names)
    half = np.size(y) // (d + 2) // 2
    if half < 4:
        return None
    idx = sobol_indices(np.asarray(y, float)[: half * (d + 2)], names, level, seed)
    outside = [f"{n} {k}" for n in names for k in ("S1", "ST")
               if abs(full[n][k] - idx[n][k]) > idx[n][k + "_conf"]]
    return {"base_samples": int(half), "indices": idx, "stable": not outside, "outside": outside}


def finite_or_none(x):
    return x if isinstance(x, (int, float)) and math.isfinite(x) else None
