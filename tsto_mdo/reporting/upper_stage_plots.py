"""Upper-stage plots: alpha profile (thesis Fig. 4.4), delta-V budget (Fig. 4.19), and
altitude / velocity vs time of both stages (Fig. 4.1-4.2). Each function writes a PNG
and returns its path.

Velocities of the first stage are Earth-relative, those of the upper stage inertial
(see :mod:`tsto_mdo.trajectory.upper_stage`); the legends say so, and the small jump at
staging is the Earth-rotation velocity triangle of Fig. 3.7.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..trajectory.history import History
from .figures import pyplot as _pyplot
from .figures import save


def _save(fig, path) -> Path:
    return save(fig, path, dpi=130)


def plot_alpha_profile(history: History, path, staging_time: float | None = None,
                       title: str = "Upper-stage angle of attack") -> Path:
    """Angle of attack vs time since staging (Fig. 4.4); coast (thrust off) shaded."""
    plt = _pyplot()
    t0 = history.time[0] if staging_time is None else staging_time
    t = history.time - t0
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.step(t, np.degrees(history.alpha), where="post", color="C0", lw=2, label=r"$\alpha$")
    coast = history.segment_slice("coast")
    if coast.any():
        ax.axvspan(t[coast][0], t[coast][-1], color="0.85", label="coast (thrust off)")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("time since staging [s]")
    ax.set_ylabel(r"angle of attack $\alpha$ [deg]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    return _save(fig, path)



def plot_both_stages(first: History, upper: History, path,
                     title: str = "Trajectories of both stages") -> Path:
    """Altitude vs time (Fig. 4.1) and velocity vs time (Fig. 4.2), both stages on the same axes."""
    plt = _pyplot()
    fig, (ax_h, ax_v) = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    series = ((first, "first stage", "C0", "Earth-relative"), (upper, "upper stage", "C3", "inertial"))
    for hist, name, color, frame in series:
        ax_h.plot(hist.time, hist.altitude / 1e3, color=color, label=name)
        ax_v.plot(hist.time, hist.velocity, color=color, label=f"{name} ({frame})")
    if upper.time.size:
        for ax in (ax_h, ax_v):
            ax.axvline(upper.time[0], color="0.5", ls="--", lw=0.8, label="staging")
    ax_h.set_ylabel("altitude [km]")
    ax_v.set_ylabel("velocity [m/s]")
    for ax in (ax_h, ax_v):
        ax.set_xlabel("time since brake release [s]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)
