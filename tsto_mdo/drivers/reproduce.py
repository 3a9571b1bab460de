"""`tsto reproduce` (`make studies`): run every thesis study of cases/studies/ and write
reports/reproduction.md -- each thesis table beside ours -- with the studies' figures.

One command regenerates everything: the sweeps are re-run from scratch by default (the
model changes as it is calibrated; ``--resume`` keeps earlier records), the tables are
rebuilt from the thesis figures shipped as package data (tsto_mdo/data/thesis_tables.toml), the PNGs are written to
reports/figures/.
"""
from __future__ import annotations

import datetime
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..case import load_case
from ..data import thesis_tables
from ..reporting.comparison import build_tables, class_counts, markdown_table
from ..reporting.row_classes import CALIBRATED, RULES
from .doe import run_doe
from .doe_plan import resolve_case
from .doe_report import DoeResult

REPO = Path(__file__).resolve().parents[2]

# study file stem -> (title, the thesis tables it reproduces, budget stage(s) to plot)
STUDIES = {
    "case_studies": ("Case studies (chapter 5) and trajectory validation (3.3)",
                     ("Table 3.1", "Table 4.1", "Baseline figures in the text", "Table 5.1", "Table 5.2",
                      "Reverse take-off table (5.3)", "Table 5.4"), ("first_stage", "upper_stage")),
    "aspect_ratio": ("Wing aspect ratio (4.2.1)", ("Table 4.2",), ("first_stage",)),
    "wing_area": ("Wing area (4.2.2)", ("Table 4.3",), ("first_stage",)),
    "sweep": ("Leading-edge sweep (4.2.3)", ("Table 4.4",), ("first_stage",)),
    "staging_angle": ("Staging flight-path angle (4.3.1)", ("Table 4.5",), ("upper_stage",)),
    "spaceports": ("Spaceport location (4.3.2)", ("Table 4.7",), ("upper_stage",)),
    "dry_mass_uncertainty": ("Dry-mass uncertainty (4.4.1)", (), ("first_stage", "upper_stage")),
    "subsonic_drag_uncertainty": ("Subsonic drag uncertainty (4.4.2)", (), ("first_stage",)),
    "supersonic_drag_uncertainty": ("Supersonic drag uncertainty (4.4.3)", (), ("first_stage",)),
    "guided_planform_cases": ("Self-steering upper stage on the planform cases the step profile cannot fly",
                              (), ("upper_stage",)),
    "closed_case_studies": ("Case studies closed (tsto close per case)", (), ("first_stage", "upper_stage")),
    "closed_planform": ("Closed planform map: wing span x leading-edge sweep", (), ()),
    "closed_load_limit": ("What a load-limited return costs, closed", (), ()),
}
# The thesis's hand-closed upper-stage propellant fractions [%] of the closed case studies:
# printed where the thesis prints one, else from its printed stage masses (boostback 2 %)
CLOSED_THESIS = (("baseline", "Table 4.1", ("baseline",)),
                 ("alternative wing", "Table 5.1", ("case_alternative_wing",)),
                 ("parallel fuselage", "Table 5.2", ("case_parallel_fuselage",)),
                 ("reverse take-off", "reverse take-off table (5.3)", ("case_reverse_takeoff",)),
                 ("boostback 2%", "Table 5.4", ("case_boostback", 0)),
                 ("boostback 4%", "Table 5.4", ("case_boostback", 1)))


def thesis_closed_pmf(thesis: dict, path: tuple) -> tuple[float, str]:
    """(PMF [%], how it was obtained) of a thesis case from its upper-stage table."""
    node = thesis[path[0]]
    if len(path) > 1:
        node = node[path[1]]
    us = node["upper_stage"]
    if "propellant_mass_fraction_pct" in us:
        return float(us["propellant_mass_fraction_pct"]), "printed"
    pmf = 100.0 * us["propellant_mass_kg"] / (us["propellant_mass_kg"] + us["dry_mass_kg"] + us["payload_mass_kg"])
    return pmf, "from its printed masses"


def closed_pmf_table(res: DoeResult, thesis: dict) -> str:
    """The thesis's hand-closed PMF beside ours, closed by the optimizer."""
    rows = {r["label"]: r for r in res.rows()}
    lines = ["| case | thesis | PMF thesis [%] | PMF ours, closed [%] | ours - thesis [points] | status | "
             "binding requirement |", "| :--- | :--- | ---: | ---: | ---: | :--- | :--- |"]
    for label, table, path in CLOSED_THESIS:
        t, how = thesis_closed_pmf(thesis, path)
        r = rows.get(label, {})
        ours = 100.0 * r.get("closure.propellant_mass_fraction", math.nan)
        diff = f"{ours - t:+.2f}" if math.isfinite(ours) else "n/a"
        note = "" if how == "printed" else f" ({how})"
        lines.append(f"| {label} | {table}{note} | {t:.2f} | {ours:.2f} | {diff} | {r.get('closure.status', 'n/a')} | "
                     f"{r.get('closure.binding_requirement', '')} |")
    return "\n".join(lines)


def closure_table(res: DoeResult) -> str:
    """Per point of a closed sweep: status, PMF, the optimum's variables and its cost."""
    rows = res.rows()
    dv_cols = [k for k in dict.fromkeys(k for r in rows for k in r)
               if k.startswith("closure.") and k.split(".", 1)[1] in {
                   "trajectory.staging_flight_path_angle_deg", "first_stage.propellant_mass_kg", "upper_stage.propellant_mass_kg"}]
    head = ["case", "status", "PMF [%]", *[c.split(".", 1)[1] for c in dv_cols], "iterations", "evaluations",
            "peak heat flux [kW/m2]", "max load factor", "binding requirement"]
    lines = ["| " + " | ".join(head) + " |", "| :--- | :--- |" + " ---: |" * (len(head) - 3) + " :--- |"]
    for r in rows:
        fmt = lambda v: "n/a" if not isinstance(v, (int, float)) or not math.isfinite(v) else f"{v:.5g}"  # noqa: E731
        vals = [r["label"], r.get("closure.status", r["status"]),
                fmt(100.0 * r.get("closure.propellant_mass_fraction", math.nan)),
                *[fmt(r.get(c, math.nan)) for c in dv_cols], fmt(r.get("closure.iterations", math.nan)),
                fmt(r.get("closure.evaluations", math.nan)), fmt(r.get("return.peak_heat_flux_kW_m2", math.nan)),
                fmt(r.get("return.max_load_factor", math.nan)), str(r.get("closure.binding_requirement", ""))]
        lines.append("| " + " | ".join(vals) + " |")
    best = [r for r in rows if r.get("closure.status") == "closed"]
    if best:
        b = min(best, key=lambda r: r["closure.propellant_mass_fraction"])
        lines += ["", f"Best closed point: {b['label']} (PMF {100 * b['closure.propellant_mass_fraction']:.3f} %)."]
    return "\n".join(lines)
FS_TERMS = ("flight_velocity", "gravity_loss", "aerodynamic_loss", "pressure_loss", "steering_loss", "total")
US_TERMS = ("flight_velocity", "gravity_loss", "steering_loss", "total")


@dataclass
class ReproduceResult:
    results: dict  # study stem -> DoeResult
    tables: dict  # thesis table -> rows
    report_path: Path
    figures: list = field(default_factory=list)
    summary: str = ""


def load_thesis(path: str | Path | None = None) -> dict:
    """The thesis figures: the package's copy, or the TOML file ``path``."""
    if path is None:
        return thesis_tables()
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def unknown_studies(studies_dir, only) -> str | None:
    """The sentence naming the entries of ``only`` that are no study file of ``studies_dir``
    and listing the studies there (None when every one is)."""
    stems = sorted(p.stem for p in Path(studies_dir).glob("*.toml"))
    unknown = sorted(set(only or ()) - set(stems))
    if not unknown:
        return None
    return (f"--only {' '.join(unknown)}: no such study in {studies_dir}; the studies are: "
            f"{', '.join(stems) or 'none'}")


def run_studies(studies_dir, out_root, *, procs: int = 1, resume: bool = False, only=None,
                progress: bool = True) -> dict[str, DoeResult]:
    """Run every study file (or those named in ``only``); returns stem -> DoeResult."""
    problem = unknown_studies(studies_dir, only)
    if problem:
        raise ValueError(problem)
    results = {}
    for path in sorted(Path(studies_dir).glob("*.toml")):
        if only is not None and path.stem not in only:
            continue
        results[path.stem] = run_doe(path, Path(out_root) / path.stem, procs=procs, fresh=not resume,
                                     progress=progress, plots=False)
    return results


def case_as_run(res: DoeResult, label: str):
    """The full case config of one case of a sweep (None if it cannot be resolved)."""
    if not getattr(res, "source", None):
        return None
    planned = next((p for p in res.plan if p.label == label), None)
    return resolve_case(load_case(res.source), planned).full_config if planned is not None else None


def make_lookups(results: dict[str, DoeResult]):
    """(lookup, config_value) over sweep results, for :func:`build_tables`."""
    configs: dict = {}

    def lookup(study, label, output):
        res = results.get(study)
        if res is None:
            return math.nan
        try:
            return res.value(label, output)
        except KeyError:
            return math.nan

    def config_value(study, label, key):
        res = results.get(study)
        if res is None:
            return math.nan
        if (study, label) not in configs:
            configs[(study, label)] = case_as_run(res, label)
        cfg = configs[(study, label)]
        if cfg is None:
            return math.nan
        node = cfg
        for part in key.replace("]", "").replace("[", ".").split("."):
            node = node[int(part)] if part.isdigit() else getattr(node, part)
        return float(node)

    return lookup, config_value


def _budgets(res: DoeResult, stage: str) -> dict:
    terms = FS_TERMS if stage == "first_stage" else US_TERMS
    out = {}
    for row in res.rows():
        vals = {t: row.get(f"{stage}.delta_v_m_s.{t}", math.nan) for t in terms}
        if all(math.isfinite(v) for v in vals.values()):
            out[row["label"]] = vals
    return out


def study_figures(stem: str, res: DoeResult, fig_dir: Path) -> list[Path]:
    """Delta-V budget bars of a study's cases and their trajectories overlaid."""
    from ..reporting.budget_plot import plot_delta_v_budget
    paths = []
    title = STUDIES.get(stem, (stem,))[0]
    for stage in STUDIES.get(stem, ("", (), ("first_stage",)))[2]:
        budgets = _budgets(res, stage)
        if not budgets:
            continue
        path = fig_dir / f"{stem}_{stage}_delta_v.png"
        name = "First" if stage == "first_stage" else "Upper"
        paths.append(plot_delta_v_budget(budgets, path, stage, title=f"{name}-stage delta-V budget: {title}"))
    traj = plot_study_trajectories(res, fig_dir / f"{stem}_trajectories.png", title)
    if traj is not None:
        paths.append(traj)
    return paths


def case_histories(res: DoeResult) -> dict:
    """label -> (first-stage history, upper-stage history), re-flown for the plots."""
    import openmdao.api as om
    from ..groups.mission import build_mission_problem, mission_histories
    config = load_case(res.source)
    out = {}
    for planned in res.plan:
        r = resolve_case(config, planned)
        if r.error:
            continue
        prob = build_mission_problem(r.full_config)
        try:
            prob.run_model()
        except (om.AnalysisError, RuntimeError):
            pass
        _table, fs, us = mission_histories(prob)
        out[planned.label] = (getattr(fs, "history", None) if fs is not None else None,
                              getattr(us, "history", None) if us is not None else None)
    return out


def plot_study_trajectories(res: DoeResult, path: Path, title: str) -> Path | None:
    """Altitude and velocity vs time (both stages) and first-stage altitude vs downrange."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    hist = case_histories(res)
    if not any(h[0] is not None for h in hist.values()):
        return None
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for k, (label, (fs, us)) in enumerate(hist.items()):
        color = f"C{k % 10}"
        for h, ls in ((fs, "-"), (us, "--")):
            if h is None or not len(h.time):
                continue
            axes[0].plot(h.time, h.altitude / 1e3, ls, color=color, lw=1.2, label=label if h is fs else None)
            axes[1].plot(h.time, h.velocity, ls, color=color, lw=1.2)
        if fs is not None and len(fs.time):
            axes[2].plot(fs.downrange / 1e3, fs.altitude / 1e3, "-", color=color, lw=1.2)
    axes[0].set(xlabel="time [s]", ylabel="altitude [km]", title="altitude (dashed: upper stage)")
    axes[1].set(xlabel="time [s]", ylabel="velocity [m/s]", title="velocity")
    axes[2].set(xlabel="downrange [km]", ylabel="altitude [km]", title="first stage, altitude vs downrange")
    axes[0].set_ylim(0, 700)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _our_table(res: DoeResult) -> str:
    outs = list(res.outputs)
    head = "| case | status | " + " | ".join(outs) + " |\n| :--- | :--- |" + " ---: |" * len(outs)
    lines = [head]
    for row in res.rows():
        vals = " | ".join("n/a" if not math.isfinite(row.get(o, math.nan)) else f"{row[o]:.4g}" for o in outs)
        status = row["status"] if row["status"] == "ok" else f"{row['status']}: {row['message']}"
        lines.append(f"| {row['label']} | {status} | {vals} |")
    return "\n".join(lines)


def _report_header(tables: dict) -> list[str]:
    """The report's opening: what it is, the row classes, the summary and the calibrated inputs."""
    signs = [r.sign_agrees for rows in tables.values() for r in rows if r.sign_agrees is not None]
    counts = class_counts(tables)
    return [
        "# Reproduction of the thesis studies",
        "",
        f"Generated by `tsto reproduce` (`make studies`) on {datetime.date.today().isoformat()}; "
        "do not edit by hand: re-run the command after any model change.",
        "",
        "Each thesis table is set beside our result: *thesis* is the published number "
        "(tsto_mdo/data/thesis_tables.toml), *ours* the model's, *diff %* = (ours - thesis) / thesis. "
        "Sensitivity tables also give the change from each study's own baseline and whether its "
        "sign agrees with the thesis. Rows of a failed case show n/a with the reason; no thesis "
        "number is left out. Thrust and Isp are compared as vacuum values (see cases/baseline.toml).",
        "",
        "Each row has a *class* (tsto_mdo/reporting/row_classes.py): *input* when ours is a case "
        "input (or follows from inputs alone, or is a target the model is steered to), *calibrated* "
        "when an input the thesis does not print was chosen to make that number match (the input is "
        "named), *predicted* otherwise. *tol %* is the relative tolerance the tests hold that "
        "quantity to (tsto_mdo/reporting/tolerances.py, the table the tests import; '-' where no "
        "test compares it with the thesis; Table 3.1 is held to its published column, as "
        "tests/test_maddock.py does), *within* says whether a predicted number meets it.",
        "",
        f"Summary: {counts.sentence()}; sensitivity signs agree in {sum(signs)} of {len(signs)} changes.",
        "",
        "Calibrated inputs (what each was chosen to reproduce):",
        "",
        *[f"- {', '.join(f'`{k}`' for k in r.inputs)} -> {', '.join(r.keys)}"
          f"{' (baseline case)' if r.cases == 'baseline' else ''}: {r.why}"
          for r in RULES if r.cls == CALIBRATED],
        "",
        "| study | cases | ok | failed |",
        "| :--- | ---: | ---: | ---: |",
    ]


def _study_section(stem: str, res, tables: dict, figures: list, report_dir: Path) -> list[str]:
    """One study's section: its thesis tables beside ours, closures, every case, its figures."""
    title, table_names, _stages = STUDIES.get(stem, (stem, (), ()))
    lines = [f"## {title}", "", f"Study file: `cases/studies/{stem}.toml`; records: `{res.out_dir}`.", ""]
    for name in table_names:
        if name in tables:
            lines += [f"### {name}", "", markdown_table(tables[name]), ""]
    if stem == "closed_case_studies":
        lines += ["### Closed PMF beside the thesis's hand-closed designs", "",
                  closed_pmf_table(res, load_thesis()), ""]
    if any("closure.status" in r for r in res.rows()):
        lines += ["Closures (`tsto close` per point):", "", closure_table(res), ""]
    lines += ["Our results (every case of the study):", "", _our_table(res), ""]
    for fig in figures:
        rel = Path(fig).resolve().relative_to(report_dir.resolve()) if Path(fig).resolve().is_relative_to(
            report_dir.resolve()) else fig
        lines.append(f"![{Path(fig).stem}]({rel})")
    lines.append("")
    return lines


def write_report(results: dict, tables: dict, figures: dict, path: Path) -> Path:
    """reports/reproduction.md: per study, the thesis tables beside ours and the figures."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = _report_header(tables)
    ordered = [s for s in STUDIES if s in results] + [s for s in results if s not in STUDIES]
    for stem in ordered:
        res = results[stem]
        lines.append(f"| {STUDIES.get(stem, (stem,))[0]} | {len(res.plan)} | {res.n_ok} | {res.n_failed} |")
    lines.append("")
    for stem in ordered:
        lines += _study_section(stem, results[stem], tables, figures.get(stem, []), path.parent)
    from ..outdir import atomic_write_text
    atomic_write_text(path, "\n".join(lines))
    return path


def reproduce(studies_dir="cases/studies", report_path="reports/reproduction.md", out_root="out/studies", *,
              procs: int = 1, resume: bool = False, thesis_path=None, figures: bool = True,
              only=None, progress: bool = True) -> ReproduceResult:
    """Run the studies, compare with the thesis tables, write the report and its figures."""
    results = run_studies(studies_dir, out_root, procs=procs, resume=resume, only=only, progress=progress)
    thesis = load_thesis(thesis_path)
    lookup, config_value = make_lookups(results)
    tables = build_tables(thesis, lookup, config_value)
    report_path = Path(report_path)
    figs: dict = {}
    if figures:
        fig_dir = report_path.parent / "figures"
        fig_dir.mkdir(parents=True, exist_ok=True)
        for stem, res in results.items():
            figs[stem] = study_figures(stem, res, fig_dir)
            if stem == "closed_planform":  # the map of closed PMF, the closed region hatched
                from ..reporting.doe_plots import plot_contours
                rows, factors = res.rows(), list(res.plan[0].factors)
                figs[stem] += plot_contours(rows, factors[0], factors[1], ["closure.propellant_mass_fraction"],
                                            fig_dir)
    write_report(results, tables, figs, report_path)
    signs = [r.sign_agrees for rows in tables.values() for r in rows if r.sign_agrees is not None]
    summary = (f"{len(results)} studies, {sum(len(r.plan) for r in results.values())} cases; "
               f"{class_counts(tables).sentence()}; "
               f"sensitivity signs agree in {sum(signs)} of {len(signs)}; report: {report_path}")
    return ReproduceResult(results, tables, report_path, [p for v in figs.values() for p in v], summary)
