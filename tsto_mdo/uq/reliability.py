"""`tsto close CASE --reliability P`: the least upper-stage PMF whose probability of success
under the case's ``[[uncertainty.parameters]]`` is at least P, verified by a fresh sample.

Sequential optimisation and reliability assessment with shifted constraints (the idea of
Du & Chen 2004, J. Mech. Des. 126(2):225, "SORA", with sample quantiles in place of most
probable points): each round closes the design (:func:`tsto_mdo.drivers.close.close`) with
its margin constraints moved by a shift, then runs a Monte Carlo study of that closed design
(:func:`tsto_mdo.uq.study.run_uq`). When the study's success share reaches P the round is
kept; otherwise each margin's shift grows by how far its sample quantile lies on the failing
side (:func:`next_shifts`), each margin at the Bonferroni level 1 - (1 - a) / m of the m
margins so that together they reach a, P raised by the sampling error of the study
(:func:`aim`), and the design is closed again. The kept design is
then assessed on a fresh sample (another seed): its probability and Wilson interval are the
result, "verified" when that probability is at least P. ``OUT/reliability.json`` records the
rounds, ``OUT/reliability_rounds.png`` plots them (PMF and probability per round).

Costs: every round is a closure (an optimisation) plus ``uncertainty.samples`` runs; the
verification another ``samples`` runs.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from ..case import CaseConfig, load_case, with_overrides
from ..drivers.doe_plan import DoeError
from ..outdir import atomic_write_text
from ..registry import DOWNRANGE_AT_LANDING, PROPELLANT_REMAINING, REQUIREMENTS
from .analysis import UQ_OUTPUTS

# the closure's margin constraints that are shifted: summary key -> the failing side of 0. Not
# the coast floor: a self-steering upper stage holds its coast on the floor itself (margin 0
# whenever it binds), and with the alpha steps a coast below the floor is an orbit not
# reached, which fails the propellant row too (tsto_mdo.reporting.mission_summary)
SHIFTABLE = {DOWNRANGE_AT_LANDING: "above", PROPELLANT_REMAINING: "below"}
# their refs (scales), as the closure's own (tsto_mdo.registry.REQUIREMENTS)
REFS = {key: REQUIREMENTS[key].ref for key in SHIFTABLE}
VERIFY_SEED_OFFSET = 1_000_003  # the verification sample's seed: the study's + this


@dataclasses.dataclass
class ReliabilityResult:
    status: str  # "verified" | "not verified" | "cannot close"
    target: float
    rounds: list[dict]
    verification: dict | None
    design_case: Path | None
    report: str


def aim(target: float, n: int, z: float = 1.96) -> float:
    """The probability a round aims at: the target plus the half-width of a binomial interval
    of n samples at it (z sqrt(t (1 - t) / n)), so that a design that reaches its aim is still
    at the target on a fresh sample of the same size (about 97.5 % of the time)."""
    return min(target + z * float(np.sqrt(target * (1.0 - target) / max(n, 1))), 0.5 * (1.0 + target))


def next_shifts(shifts: dict, samples: dict, target: float) -> dict:
    """Shifts of the next round. ``samples``: output key -> its values over the Monte Carlo
    sample of the current design (NaN: a failed run). Each margin moves by the distance of
    its quantile at level 1 - (1 - a) / m beyond 0 on its failing side (0 if inside), a =
    :func:`aim` of the target; a failed run counts as the worst value, so failures push the
    shift (a quantile among the failed runs has no distance: the shift then doubles, plus one
    unit)."""
    keys = [k for k in shifts if k in samples]
    n = min((np.size(samples[k]) for k in keys), default=0)
    level = 1.0 - (1.0 - aim(target, n)) / max(len(keys), 1)
    out = dict(shifts)
    for key in keys:
        v = np.asarray(samples[key], float)
        if SHIFTABLE[key] == "above":
            q = np.nanquantile(np.where(np.isfinite(v), v, np.inf), level) if v.size else 0.0
            out[key] = shifts[key] + max(float(q), 0.0) if np.isfinite(q) else shifts[key] * 2.0 + 1.0
        else:
            q = np.nanquantile(np.where(np.isfinite(v), v, -np.inf), 1.0 - level) if v.size else 0.0
            out[key] = shifts[key] + max(-float(q), 0.0) if np.isfinite(q) else shifts[key] * 2.0 + 1.0
    return out


def shifted_constraints(config: CaseConfig, shifts: dict) -> list[dict]:
    """The case's own [optimize] constraints plus the shifted margins (the closure's
    defaults are replaced by name, tsto_mdo.drivers.optimize.constraint_specs)."""
    own = [dataclasses.asdict(c) for c in config.optimize.constraints if c.name not in shifts]
    for key, s in shifts.items():
        bound = {"upper": -s} if SHIFTABLE[key] == "above" else {"lower": s}
        own.append({"name": key, "lower": "none", "upper": "none", "ref": REFS[key], **bound})
    return own


def _margins() -> dict:
    """The shifted margins of the first round, all at 0 (the nominal closure)."""
    return {k: 0.0 for k in SHIFTABLE}


def close_reliable(path_or_config, out_dir, target: float, *, max_rounds: int = 4, procs: int = 1,
                   free_ascent: bool = False, guidance: str | None = None, progress: bool = True,
                   closer=None, assessor=None) -> ReliabilityResult:
    """See the module docstring. ``closer(config, out) -> (status, pmf, design config)`` and
    ``assessor(config, out, seed) -> (success dict, {output: values})`` default to the
    closure and the Monte Carlo study; they are parameters so the loop can be checked alone."""
    config = path_or_config if isinstance(path_or_config, CaseConfig) else load_case(path_or_config)
    if not config.uncertainty.parameters:
        raise DoeError("uncertainty.parameters: --reliability needs the case's [[uncertainty.parameters]]")
    out = Path(out_dir)
    closer = closer or (lambda c, o: _close(c, o, free_ascent=free_ascent, guidance=guidance))
    assessor = assessor or (lambda c, o, seed: _assess(c, o, seed, procs=procs, progress=progress))
    shifts, rounds, kept = _margins(), [], None
    for k in range(max_rounds):
        # round 0 (no shift) is the case's own closure, as `tsto close` poses it: with case
        # constraints set, tsto_mdo.drivers.close.reduced_applies refuses the reduced space
        shifted = (config if not any(shifts.values())
                   else with_overrides(config, {"optimize.constraints": shifted_constraints(config, shifts)}))
        status, pmf, design = closer(shifted, out / f"round{k}")
        entry = {"round": k, "shifts": dict(shifts), "closure": status, "propellant_mass_fraction": pmf}
        rounds.append(entry)
        if status != "closed":
            break
        success, samples = assessor(design, out / f"round{k}" / "uq", config.uncertainty.seed)
        entry["success"] = success
        kept = design
        if success["probability"] >= target:
            break
        shifts = next_shifts(shifts, samples, target)
    return _finish(config, out, target, rounds, kept, assessor)


def _finish(config, out: Path, target, rounds, kept, assessor) -> ReliabilityResult:
    reached = bool(rounds) and rounds[-1].get("success", {}).get("probability", -1.0) >= target
    verification, design_path = None, None
    if kept is not None and reached:
        verification, _ = assessor(kept, out / "verify", config.uncertainty.seed + VERIFY_SEED_OFFSET)
        status = "verified" if verification["probability"] >= target else "not verified"
    else:
        status = "cannot close" if not kept or rounds[-1]["closure"] != "closed" else "not verified"
    if kept is not None:
        from ..case import dump_case
        out.mkdir(parents=True, exist_ok=True)
        design_path = atomic_write_text(out / "reliable.toml", dump_case(kept, header=(
            f"Design of case '{config.case.name}' closed for a success probability >= {target} "
            f"(tsto close --reliability): {status}")))
    record = {"target": target, "status": status, "rounds": rounds, "verification": verification,
              "design_case": design_path.name if design_path else None}
    atomic_write_text(out / "reliability.json", json.dumps(record, indent=1, default=float) + "\n")
    if rounds:
        from ..reporting.uq_plots import plot_reliability
        plot_reliability(record, out / "reliability_rounds.png")
    return ReliabilityResult(status, target, rounds, verification, design_path, _report(record))


def _report(record: dict) -> str:
    lines = [f"Reliability closure (target {record['target']}): {record['status']}"]
    for r in record["rounds"]:
        p = r.get("success")
        lines.append(f"  round {r['round']}: shifts {r['shifts']}, {r['closure']}, PMF {r['propellant_mass_fraction']:.5f}"
                     + (f", P = {p['probability']:.3f} [{p['interval'][0]:.3f}, {p['interval'][1]:.3f}]" if p else ""))
    v = record["verification"]
    if v:
        lines.append(f"  verification (fresh sample of {v['samples']}): P = {v['probability']:.3f} "
                     f"[{v['interval'][0]:.3f}, {v['interval'][1]:.3f}]")
    return "\n".join(lines)


def _close(config, out: Path, *, free_ascent: bool, guidance: str | None):
    from ..drivers.close import close
    result = close(config, out, verbose=False, free_ascent=free_ascent, guidance=guidance)
    design = load_case(result.optimization.optimum_case) if result.optimization.optimum_case else config
    return closure_status(result), result.propellant_mass_fraction, design


def closure_status(result) -> str:
    """The closure's status, "cannot close" when it meets the runway and orbit but not the
    shifted bounds it was posed (the closure's "feasible" is the summary's constraint table,
    which knows no case constraint): worst violation above the optimizer's tolerance."""
    tol = float(result.optimization.summary.get("optimization", {}).get("feasibility_tolerance", 0.0))
    if result.status == "closed" and result.worst_violation > max(tol, 1e-9):
        return "cannot close"
    return result.status


def _assess(config, out: Path, seed: int, *, procs: int, progress: bool):
    from .study import run_uq
    mc = with_overrides(config, {"uncertainty.method": "monte_carlo", "uncertainty.seed": seed})
    res = run_uq(mc, out, procs=procs, progress=progress, one_at_a_time=False)
    with res.samples_path.open() as fh:
        import csv
        rows = [r for r in csv.DictReader(fh) if r["label"].startswith("monte_carlo")]
    samples = {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in UQ_OUTPUTS}
    return res.summary["success"], samples
