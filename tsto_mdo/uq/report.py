"""uq_report.md of a UQ study (:func:`markdown`), from its ``uq_summary.json`` dict."""
from __future__ import annotations


def _f(x, fmt=".4g") -> str:
    return "n/a" if x is None else format(x, fmt)


def _parameters(s: dict) -> list[str]:
    lines = ["| parameter | distribution | nominal | 5th pct | 95th pct |", "|---|---|---|---|---|"]
    lines += [f"| {p['name']} | {p['distribution']} | {_f(p['nominal'])} | {_f(p['p05'])} | {_f(p['p95'])} |"
              for p in s["parameters"]]
    return lines


def _success(s: dict) -> list[str]:
    p = s["success"]
    lo, hi = p["interval"]
    lines = [f"**Probability of success: {_f(p['probability'], '.3f')}** ({p['count']} of {p['samples']} "
             f"independent samples; {100 * p['confidence_level']:.0f} % Wilson interval "
             f"[{_f(lo, '.3f')}, {_f(hi, '.3f')}]). The nominal design "
             f"{'succeeds' if p['nominal_design_succeeds'] else 'does not succeed'}.", "",
             f"Success: {p['definition']}.", ""]
    if p["failed_requirements"]:
        lines += ["| requirement failed | samples |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in sorted(p["failed_requirements"].items(), key=lambda kv: -kv[1])]
    return lines


def _outputs(s: dict) -> list[str]:
    lines = ["| output | nominal | mean | std | 5th pct | median | 95th pct | share failing |",
             "|---|---|---|---|---|---|---|---|"]
    for key, o in s["outputs"].items():
        if not o.get("n"):
            lines.append(f"| {key} | {_f(o.get('nominal'))} | no finite sample | | | | | |")
            continue
        lines.append(f"| {key} | {_f(o['nominal'])} | {_f(o['mean'])} | {_f(o['std'])} | {_f(o['p05'])} | "
                     f"{_f(o['p50'])} | {_f(o['p95'])} | {_f(o['failure_share'], '.3f')} |")
    return lines


def _sobol(s: dict) -> list[str]:
    if not s.get("sobol"):
        return ["No Sobol indices: the study is a Monte Carlo one (uncertainty.method = \"sobol\" gives them)."]
    lines = []
    for key, entry in s["sobol"].items():
        lines += [f"**{key}**", ""]
        if entry["indices"] is None:
            lines += [f"not computed: {entry['reason']}", ""]
            continue
        lines += ["| parameter | S1 | +/- | ST | +/- |", "|---|---|---|---|---|"]
        rows = sorted(entry["indices"].items(), key=lambda kv: -kv[1]["ST"])
        lines += [f"| {n} | {v['S1']:.3f} | {v['S1_conf']:.3f} | {v['ST']:.3f} | {v['ST_conf']:.3f} |" for n, v in rows]
        lines += ["", *_halving(entry.get("half"), s["base_samples"]), ""]
    return lines


def _halving(half: dict | None, n: int) -> list[str]:
    if not half:
        return []
    h = half["base_samples"]
    if half["stable"]:
        return [f"Stable between N = {h} and 2N = {n}: every index at {n} lies inside the interval of the "
                f"estimate from the first {h} base points."]
    return [f"Not stable between N = {h} and 2N = {n}: outside the N = {h} interval: {', '.join(half['outside'])}."]


def _oat(s: dict) -> list[str]:
    lines = []
    for key, per in s["one_at_a_time"].items():
        lines += [f"**{key}** (nominal {_f(s['outputs'][key]['nominal'])})", "",
                  "| parameter | low value | output | high value | output |", "|---|---|---|---|---|"]
        lines += [f"| {n} | {_f(v['low_value'])} | {_f(v['at_low'])} | {_f(v['high_value'])} | {_f(v['at_high'])} |"
                  for n, v in per.items()]
        lines.append("")
    return lines


def markdown(s: dict) -> str:
    r = s["runs"]
    cost = s.get("cost", {})
    head = [f"# Uncertainty study of `{s['case']}`", "",
            f"Method: {s['method']} ({s['base_samples']} base samples, seed {s['seed']}); runs: {r['planned']} "
            f"planned, {r['ok']} ok, {r['failed']} failed, {r['missing']} not run."
            + (f" Cost: {_f(cost.get('per_run_s'), '.3g')} s per run on {cost.get('procs')} process(es)."
               if cost.get("per_run_s") else ""), ""]
    parts = [("Parameters", _parameters(s)), ("Success", _success(s)), ("Outputs", _outputs(s)),
             ("Sobol indices (first order S1, total ST, bootstrap half-widths)", _sobol(s)),
             ("One at a time (5th / 95th percentile, the others nominal)", _oat(s))]
    for title, lines in parts:
        head += [f"## {title}", "", *lines, ""]
    if s.get("files", {}).get("plots"):
        head += ["## Figures", ""] + [f"![{p}]({p})" for p in s["files"]["plots"]] + [""]
    return "\n".join(head)
