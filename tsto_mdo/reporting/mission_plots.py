"""All PNGs of a mission run: both trajectories, budgets, upper-stage alpha, aero polars."""
from __future__ import annotations

from pathlib import Path

from .first_stage_plots import plot_first_stage
from .upper_stage_plots import plot_alpha_profile, plot_both_stages
from .budget_plot import plot_delta_v_budget


def plot_mission(prob, config, out_dir) -> list[Path]:
    """Write every plot the run's results allow; returns the paths written."""
    out = Path(out_dir)
    paths: list[Path] = []
    from ..groups.mission import mission_histories
    table, fs, us = mission_histories(prob)
    if fs is not None:
        paths += plot_first_stage(fs, out)
    if us is not None and us.history is not None:
        paths.append(plot_alpha_profile(us.history, out / "upper_stage_alpha.png", staging_time=us.staging_time))
        paths.append(plot_delta_v_budget({config.case.name: us.delta_v_dict()}, out / "upper_stage_delta_v.png",
                                         "upper_stage"))
        if fs is not None:
            paths.append(plot_both_stages(fs.history, us.history, out / "both_stages.png"))
    if table is not None:
        from .aero_plots import plot_aero_table
        paths.append(plot_aero_table(table, out / "aero_polars.png", title=config.case.name))
    return paths
