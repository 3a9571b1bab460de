"""Plots of a UQ study (`tsto uq`, tsto_mdo.uq.study): Sobol bars with their bootstrap
intervals, margin histograms with the failing side shaded, and the one-at-a-time tornado
beside the total Sobol indices of the same output."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .figures import pyplot as _plt
from .figures import save


def _short(name: str) -> str:
    return name.replace("uncertainty.", "").replace(".engine.thrust_quality_factor", " zeta_F")


def plot_sobol(summary: dict, out: Path) -> list[Path]:
    """One bar chart per output: S1 and ST per parameter with the bootstrap half-widths."""
    plt = _plt()
    paths = []
    for key, entry in (summary.get("sobol") or {}).items():
        if not entry.get("indices"):
            continue
        idx = entry["indices"]
        names = sorted(idx, key=lambda n: -idx[n]["ST"])  # the most influential first
        x = np.arange(len(names))
        fig, ax = plt.subplots(figsize=(max(6.0, 0.7 * len(names) + 2), 4.0))
        ax.bar(x - 0.2, [idx[n]["S1"] for n in names], 0.4, yerr=[idx[n]["S1_conf"] for n in names],
               capsize=3, label="first order S1")
        ax.bar(x + 0.2, [idx[n]["ST"] for n in names], 0.4, yerr=[idx[n]["ST_conf"] for n in names],
               capsize=3, label="total ST")
        ax.set_xticks(x, [_short(n) for n in names], rotation=35, ha="right")
        ax.set_ylabel("Sobol index")
        ax.set_title(f"{key}: Sobol indices ({100 * summary['success']['confidence_level']:.0f} % bootstrap)")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.legend()
        fig.tight_layout()
        paths.append(save(fig, out / f"sobol_{key.replace('.', '_')}.png"))
    return paths


def plot_margins(summary: dict, rows: list[dict], prob_rows, out: Path) -> Path:
    """Histograms of the study's outputs over its independent samples, failing side shaded
    (``summary["outputs"][key]["fails"]``: "above" or "below" 0)."""
    plt = _plt()
    keys = list(summary["outputs"])
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, key in zip(axes.ravel(), keys):
        v = np.array([float(rows[i].get(key, math.nan)) if rows[i].get("status") == "ok" else math.nan
                      for i in prob_rows])
        v = v[np.isfinite(v)]
        ax.set_title(key, fontsize=9)
        if v.size == 0:
            ax.text(0.5, 0.5, "no finite sample", ha="center", transform=ax.transAxes)
            continue
        ax.hist(v, bins=max(5, min(40, v.size // 5)), color="tab:blue", alpha=0.8)
        lo, hi = min(v.min(), 0.0), max(v.max(), 0.0)
        pad = 0.05 * (hi - lo or 1.0)
        if summary["outputs"][key].get("fails") == "above":
            ax.axvspan(0.0, hi + pad, color="tab:red", alpha=0.15, label="fails")
        else:
            ax.axvspan(lo - pad, 0.0, color="tab:red", alpha=0.15, label="fails")
        ax.axvline(0.0, color="tab:red", lw=1)
        ax.set_xlim(lo - pad, hi + pad)
        ax.set_ylabel("samples")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, out / "margins.png")


def plot_tornado(summary: dict, out: Path) -> list[Path]:
    """Per output: the one-at-a-time swings (5th / 95th percentile, thesis section 4.4 style)
    as a tornado, beside the total Sobol indices when the study has them."""
    plt = _plt()
    paths = []
    for key, per in summary["one_at_a_time"].items():
        nominal = summary["outputs"][key]["nominal"]
        if nominal is None or not math.isfinite(nominal):
            continue
        names = sorted(per, key=lambda n: -_swing(per[n], nominal))
        sob = (summary.get("sobol") or {}).get(key, {}).get("indices")
        fig, axes = plt.subplots(1, 2 if sob else 1, figsize=(11 if sob else 6.5, 0.45 * len(names) + 2),
                                 squeeze=False)
        ax = axes[0, 0]
        y = np.arange(len(names))[::-1]
        for yi, n in zip(y, names):
            for end, color, dy in (("at_low", "tab:blue", 0.2), ("at_high", "tab:orange", -0.2)):
                v = per[n][end]
                if v is not None and math.isfinite(v):
                    ax.barh(yi + dy, v - nominal, left=nominal, height=0.4, color=color, alpha=0.85)
                else:  # the run at that end failed (or has not run): said, not left blank
                    ax.text(nominal, yi + dy, " no result", va="center", fontsize=7, color=color)
        ax.axvline(nominal, color="k", lw=0.8)
        ax.set_yticks(y, [_short(n) for n in names])
        ax.set_xlabel(f"{key} (blue: 5th pct, orange: 95th pct)")
        ax.set_title("one at a time")
        if sob:
            ax2 = axes[0, 1]
            ax2.barh(y, [sob[n]["ST"] for n in names], xerr=[sob[n]["ST_conf"] for n in names], capsize=3)
            ax2.set_yticks(y, [_short(n) for n in names])
            ax2.set_xlabel("total Sobol index ST")
            ax2.set_title("global (all parameters varying)")
        fig.tight_layout()
        paths.append(save(fig, out / f"tornado_{key.replace('.', '_')}.png"))
    return paths


def _swing(entry: dict, nominal: float) -> float:
    vals = [v for v in (entry["at_low"], entry["at_high"]) if v is not None and math.isfinite(v)]
    return max((abs(v - nominal) for v in vals), default=0.0)


def plot_uq(summary: dict, plan, rows: list[dict], config, out_dir) -> list[Path]:
    """Every figure of a study into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_margins(summary, rows, plan.probability_rows(), out), *plot_tornado(summary, out), *plot_sobol(summary, out)]


def plot_reliability(record: dict, path) -> Path:
    """`tsto close --reliability`: per round, the closed PMF (left) and the Monte Carlo
    success probability with its Wilson interval (right), the target and the verification
    sample (``record``: the reliability.json dict)."""
    plt = _plt()
    rounds = record["rounds"]
    k = np.array([r["round"] for r in rounds])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    pmf = np.array([r["propellant_mass_fraction"] for r in rounds], float)
    closed = np.array([r["closure"] == "closed" for r in rounds])
    a1.plot(k[closed], pmf[closed], "o-", label="closed")
    if (~closed).any():  # where the closure stopped, not a closed design
        a1.plot(k[~closed], pmf[~closed], "x", color="tab:red", ms=9, label="not closed (where it stopped)")
    a1.legend(fontsize=8)
    a1.set_xlabel("round")
    a1.set_ylabel("closed upper-stage PMF")
    a1.set_title("closure of each round (round 0: nominal margins)")
    done = [r for r in rounds if r.get("success")]
    if done:
        p = np.array([r["success"]["probability"] for r in done])
        lo = p - np.array([r["success"]["interval"][0] for r in done])
        hi = np.array([r["success"]["interval"][1] for r in done]) - p
        a2.errorbar([r["round"] for r in done], p, yerr=[lo, hi], fmt="o-", capsize=3, label="round's sample")
    v = record.get("verification")
    if v:
        x = (k[-1] if k.size else 0) + 0.5
        a2.errorbar([x], [v["probability"]], yerr=[[v["probability"] - v["interval"][0]],
                    [v["interval"][1] - v["probability"]]], fmt="s", color="tab:green", capsize=3,
                    label="verification (fresh sample)")
    a2.axhline(record["target"], color="tab:red", lw=1, ls="--", label=f"target {record['target']}")
    a2.set_xlabel("round")
    a2.set_ylabel("probability of success")
    a2.set_title(f"status: {record['status']}")
    a2.legend(fontsize=8, loc="lower right")
    for ax in (a1, a2):
        ax.set_xticks(k)
    fig.tight_layout()
    return save(fig, path)
