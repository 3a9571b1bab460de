"""First-stage plots like thesis Fig. 4.1-4.3 (altitude/velocity vs time, altitude vs
downrange, segments coloured and labelled) and the delta-V budget bar chart (Fig. 4.8)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from .budget_plot import plot_delta_v_budget

_NAMES = {"takeoff_run": "take-off run", "takeoff_climb": "take-off climb", "ascent": "ascent",
          "ascent_hold": "ascent (gamma hold)", "ascent_reverse": "reverse ascent",
          "ascent_reverse_hold": "reverse ascent (hold)", "pitch_over": "pitch-over",
          "coast": "coast", "reentry_1": "re-entry 1 (alpha max)",
          "reentry_2": "re-entry 2 (heat flux)", "reentry_3": "re-entry 3 (pull-out)",
          "turn": "turn", "boostback": "boostback", "glideback": "glideback", "flare": "flare",
          "landing_run": "landing run"}


def _segments_plot(ax, history, x, y):
    cmap = plt.get_cmap("tab20")
    for k, seg in enumerate(history.segments):
        m = history.segment == seg
        ax.plot(x[m], y[m], color=cmap(k % 20), lw=1.8, label=_NAMES.get(seg, seg))


def plot_first_stage(result, out_dir, prefix="first_stage") -> list[Path]:
    """Write the PNGs of one first-stage result; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    h = result.history
    paths = []
    t, alt, vel, dr = h.time, h.altitude / 1e3, h.velocity, h.downrange / 1e3
    for name, x, y, xl, yl, title in (
            ("altitude_time", t, alt, "time [s]", "altitude [km]", "Altitude vs time (cf. Fig. 4.1)"),
            ("velocity_time", t, vel, "time [s]", "velocity [m/s]", "Velocity vs time (cf. Fig. 4.2)"),
            ("altitude_downrange", dr, alt, "downrange [km]", "altitude [km]",
             "Altitude vs downrange (cf. Fig. 4.3)")):
        fig, ax = plt.subplots(figsize=(8, 5))
        _segments_plot(ax, h, x, y)
        s = result.staging
        sx = {"altitude_time": (s.time, s.altitude / 1e3), "velocity_time": (s.time, s.velocity),
              "altitude_downrange": (s.downrange / 1e3, s.altitude / 1e3)}[name]
        ax.plot(*sx, "k*", ms=12, label="staging")
        if name == "altitude_downrange":
            ax.axvline(0.0, color="grey", lw=0.8, ls="--")
            ax.annotate("runway", (0.0, 0.0), xytext=(5, 5), textcoords="offset points")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(f"First stage: {title}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best", ncol=2)
        fig.tight_layout()
        p = out / f"{prefix}_{name}.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        paths.append(p)
    paths.append(plot_delta_v_budget({"this run": result.delta_v.as_dict()}, out / f"{prefix}_delta_v.png",
                                     "first_stage"))
    return paths

