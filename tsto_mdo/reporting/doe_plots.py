"""Plots of a DOE sweep: each output against each factor, and contour maps of two-factor sweeps.

The contour maps shade the feasible region: the first stage returns to the runway and the
upper stage reaches the target orbit (:data:`FEASIBILITY`, keys of the DOE's outputs).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .figures import pyplot as _mpl
from .figures import save

# the feasible region of the contour maps: back on the runway and in orbit
FEASIBILITY = ("return.returns_to_runway", "upper_stage.orbit.reached")


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")


_UNITS = (("_kW_m2", "kW/m2"), ("_m_s", "m/s"), ("_m2", "m2"), ("_kg", "kg"), ("_km", "km"),
          ("_kN", "kN"), ("_deg", "deg"), ("_kPa", "kPa"), ("_m", "m"), ("_s", "s"))


def _pretty(name: str) -> str:
    """'staging.velocity_m_s' -> 'staging.velocity [m/s]' (unit suffixes of the key names)."""
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return name[: -len(suffix)].replace("_", " ") + f" [{unit}]"
    return name.replace("_", " ")


def feasible(row: dict) -> bool:
    """Returns to the runway and reaches orbit (a failed case is not feasible); a point of a
    closed sweep: its closure succeeded."""
    if "closure.status" in row:
        return row["closure.status"] == "closed"
    return row["status"] == "ok" and all((row.get(k) or 0.0) > 0.5 for k in FEASIBILITY)


def _axis(rows, factor):
    vals = [r[factor] for r in rows]
    if all(isinstance(v, (int, float)) for v in vals):
        return np.asarray(vals, float), None
    cats = list(dict.fromkeys(str(v) for v in vals))
    return np.asarray([cats.index(str(v)) for v in vals], float), cats


def plot_factor_sweeps(rows: list[dict], factors: list[str], outputs, out_dir: Path) -> list[Path]:
    """One PNG per factor: a panel per output, ok cases as dots, failed ones as red crosses."""
    plt = _mpl()
    paths = []
    n = len(outputs)
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    for factor in factors:
        x, cats = _axis(rows, factor)
        ok = np.array([r["status"] == "ok" for r in rows])
        feas = np.array([feasible(r) for r in rows])
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.9 * nrow), squeeze=False)
        for ax, out in zip(axes.flat, outputs):
            y = np.array([r.get(out, math.nan) for r in rows], float)
            order = np.argsort(x, kind="stable")
            good = ok[order] & np.isfinite(y[order])
            if good.sum() >= 2 and len(set(x[order][good])) == good.sum():
                ax.plot(x[order][good], y[order][good], "-", color="0.7", lw=1, zorder=1)
            ax.scatter(x[ok & feas], y[ok & feas], c="tab:green", s=22, zorder=3, label="feasible")
            ax.scatter(x[ok & ~feas], y[ok & ~feas], c="tab:blue", s=22, zorder=3, label="infeasible")
            fail = ~ok & np.isfinite(y)
            ax.scatter(x[fail], y[fail], c="tab:red", marker="x", s=28, zorder=3, label="failed")
            ax.set_title(_pretty(out), fontsize=8)
            ax.tick_params(labelsize=7)
            if cats:
                ax.set_xticks(range(len(cats)))
                ax.set_xticklabels([c.split("/")[-1].replace(".toml", "") for c in cats],
                                   rotation=30, ha="right", fontsize=6)
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        for ax in axes[-1]:
            ax.set_xlabel(_pretty(factor), fontsize=8)
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper right", fontsize=7, ncol=3)
        fig.suptitle(f"outputs vs {factor}", fontsize=10)
        fig.tight_layout(rect=(0, 0, 1, 0.94))
        paths.append(save(fig, out_dir / f"sweep_{_slug(factor)}.png"))
    return paths


def plot_contours(rows: list[dict], fx: str, fy: str, outputs, out_dir: Path) -> list[Path]:
    """Two numeric factors: a filled contour map per output with the feasible region shaded."""
    plt = _mpl()
    import matplotlib.tri as mtri
    x = np.array([r[fx] for r in rows], float)
    y = np.array([r[fy] for r in rows], float)
    if len(set(x)) < 2 or len(set(y)) < 2 or len(rows) < 4:
        return []
    feas = np.array([1.0 if feasible(r) else 0.0 for r in rows])
    # factors on their own ranges: triangulate in normalised coordinates
    xn = (x - x.min()) / (np.ptp(x) or 1.0)
    yn = (y - y.min()) / (np.ptp(y) or 1.0)
    paths = []
    for out in outputs:
        z = np.array([r.get(out, math.nan) for r in rows], float)  # NaN where not computed
        good = np.isfinite(z)
        fig, ax = plt.subplots(figsize=(6.2, 4.8))
        if good.sum() >= 3:
            try:
                tri = mtri.Triangulation(xn[good], yn[good])
                tri.x, tri.y = x[good], y[good]
                cs = ax.tricontourf(tri, z[good], levels=14, cmap="viridis")
                fig.colorbar(cs, ax=ax, label=_pretty(out))
            except (ValueError, RuntimeError):  # collinear points: no map, points only
                pass
        try:
            tri_all = mtri.Triangulation(xn, yn)
            tri_all.x, tri_all.y = x, y
            if feas.max() > 0:
                ax.tricontourf(tri_all, feas, levels=[0.5, 1.5], colors="none", hatches=["//"],
                               zorder=2)
                ax.tricontour(tri_all, feas, levels=[0.5], colors="white", linewidths=2, zorder=2)
        except (ValueError, RuntimeError):
            pass
        ax.scatter(x[feas > 0.5], y[feas > 0.5], c="white", edgecolors="k", s=30, zorder=3,
                   label="feasible (returns to runway, reaches orbit)")
        ax.scatter(x[feas < 0.5], y[feas < 0.5], c="k", marker="x", s=25, zorder=3, label="infeasible / failed")
        ax.set_xlabel(_pretty(fx))
        ax.set_ylabel(_pretty(fy))
        ax.set_title(_pretty(out), fontsize=10)
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        paths.append(save(fig, out_dir / f"contour_{_slug(out)}.png"))
    return paths


def plot_doe(result, config, out_dir) -> list[Path]:
    """All plots of a sweep result (:class:`tsto_mdo.drivers.doe_report.DoeResult`) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = result.rows()
    if not rows:
        return []
    factors = list(result.plan[0].factors)
    outputs = list(result.outputs)
    if any("closure.status" in r for r in rows):  # a closed sweep: its PMF first
        outputs = ["closure.propellant_mass_fraction"] + outputs
    paths = plot_factor_sweeps(rows, factors, outputs, out)
    numeric = [f for f in factors if all(isinstance(r[f], (int, float)) for r in rows)]
    if len(factors) == 2 and len(numeric) == 2:
        paths += plot_contours(rows, factors[0], factors[1], outputs, out)
    return paths
