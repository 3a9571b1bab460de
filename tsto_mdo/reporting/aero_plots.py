"""Plots and CSV files of the aerodynamic table (thesis Fig. 2.24-style build-up, polars)."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..aero.table import AeroTable
from ..outdir import atomic_write

DEFAULT_PLOT_MACH = (0.3, 0.8, 1.2, 2.0, 4.0, 6.0, 10.0)


def _nearest_rows(table: AeroTable, machs):
    rows = sorted({int(np.argmin(np.abs(table.mach - m))) for m in machs})
    return rows


def _plot_polars(axes, table: AeroTable, rows, colors) -> None:
    """CL, CD and L/D (positive alpha) against alpha, one curve per Mach row."""
    a = table.alpha_deg
    ld = table.lift_to_drag()
    for c, i in zip(colors, rows):
        lab = f"M = {table.mach[i]:g}"
        axes[0, 0].plot(a, table.cl[i], color=c, label=lab)
        axes[0, 1].plot(a, table.cd[i], color=c, label=lab)
        pos = a > 0
        axes[1, 0].plot(a[pos], ld[i, pos], color=c, label=lab)
    for ax, ylab in ((axes[0, 0], "$C_L$"), (axes[0, 1], "$C_D$"), (axes[1, 0], "L/D")):
        ax.set_xlabel(r"angle of attack $\alpha$ [deg]")
        ax.set_ylabel(ylab)
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.5)
    axes[0, 0].legend(fontsize=8, ncol=2)
    axes[1, 0].set_title("lift-to-drag ratio (positive alpha)", fontsize=10)
    axes[0, 0].set_title("lift coefficient", fontsize=10)
    axes[0, 1].set_title("drag coefficient", fontsize=10)


def _plot_cd0_buildup(ax, table: AeroTable) -> None:
    """The zero-lift drag build-up against Mach (the table's parts where it has them, else
    CD at alpha = 0), with the maximum L/D on a second axis."""
    ex, m = table.extra, table.mach
    if {"cd0", "cd_friction", "cd_wave", "cd_base"} <= set(ex):
        cd0_total = np.asarray(ex["cd0"], float)
        ax.plot(m, cd0_total, "k-", lw=2, label="$C_{D_0}$ total")
        ax.plot(m, ex["cd_friction"], "-", label="friction, form, excrescences")
        ax.plot(m, np.asarray(ex["cd_wave"]), "-", label="transonic rise + wave (Eq. 2.48)")
        ax.plot(m, ex["cd_base"], "-", label="every base (power off)")
    else:
        cd0_total = table.cd[:, int(np.argmin(np.abs(table.alpha_deg)))]
        ax.plot(m, cd0_total, "k-", lw=2, label=r"$C_D(\alpha=0)$")
    ax.axvline(1.0, color="grey", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xticks([0.1, 0.2, 0.5, 1, 2, 5, 10, 20])
    ax.set_xticklabels(["0.1", "0.2", "0.5", "1", "2", "5", "10", "20"])
    ax.set_xlabel("Mach number")
    ax.set_ylabel("$C_{D_0}$")
    ax.set_title("zero-lift drag build-up (cf. thesis Fig. 2.24)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_ylim(0.0, 1.6 * float(np.max(cd0_total)))
    ax.legend(fontsize=8, loc="upper right")  # the headroom above the curves
    ax2 = ax.twinx()
    ax2.plot(m, table.max_lift_to_drag()[1], "r--", lw=1, label="max L/D")
    ax2.set_ylabel("max L/D", color="r")
    ax2.tick_params(axis="y", colors="r")
    ax2.set_ylim(bottom=0.0)


def plot_aero_table(table: AeroTable, path, machs=DEFAULT_PLOT_MACH, title: str = "") -> Path:
    """PNG with CL-alpha, CD-alpha, L/D-alpha at several Mach numbers and the CD0 build-up vs Mach."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(12, 9), constrained_layout=True)
    rows = _nearest_rows(table, machs)
    _plot_polars(axes, table, rows, plt.cm.viridis(np.linspace(0.0, 0.9, len(rows))))
    _plot_cd0_buildup(axes[1, 1], table)
    fig.suptitle(title or f"Aerodynamic table, S_ref = {table.s_ref:.2f} m$^2$")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_aero_csv(table: AeroTable, directory, prefix: str = "aero") -> list[Path]:
    """Write ``<prefix>_cl.csv``, ``<prefix>_cd.csv`` (rows Mach, columns alpha [deg]) and
    ``<prefix>_mach.csv`` (per Mach: max L/D, its alpha, and the CD0 build-up)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    out = []
    for name, arr in (("cl", table.cl), ("cd", table.cd)):
        p = directory / f"{prefix}_{name}.csv"
        with atomic_write(p, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["mach \\ alpha_deg"] + [f"{x:g}" for x in table.alpha_deg])
            for m, row in zip(table.mach, arr):
                w.writerow([f"{m:g}"] + [f"{v:.6g}" for v in row])
        out.append(p)
    a_best, ld_best = table.max_lift_to_drag()
    cols = {"alpha_max_ld_deg": a_best, "max_ld": ld_best}
    for key in ("cd0", "cd_friction", "cd_wave", "cd_base", "cl_alpha"):
        if key in table.extra and np.shape(table.extra[key]) == table.mach.shape:
            cols[key] = np.asarray(table.extra[key])
    p = directory / f"{prefix}_mach.csv"
    with atomic_write(p, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mach"] + list(cols))
        for i, m in enumerate(table.mach):
            w.writerow([f"{m:g}"] + [f"{cols[k][i]:.6g}" for k in cols])
    out.append(p)
    return out
