"""The plan of a DOE sweep and how each of its cases reaches the model (:mod:`tsto_mdo.drivers.doe`).

:func:`make_plan` checks the ``[doe]`` table's factors against the case schema and lists
every case, in generator order, with its stable id (:func:`case_id`); :func:`resolve_case`
splits a planned case into the structure its problem is built with and the values of the
model inputs the sweep driver sets (:func:`input_for_key`).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from ..case import CaseConfig, CaseError, load_case, to_dict, with_overrides
from .. import names
from ..physics.checks import require_positive


class DoeError(ValueError):
    """A [doe] table that cannot be run; the message names the key and what is allowed."""


# --------------------------------------------------------------------------- factors
DERIVED = ("wing.aspect_ratio_factor", "wing.area_factor")
CATEGORICAL = ("mission.launch_site", "case_file")

_MODEL_INPUTS: dict[str, dict] = {}  # config hash -> the Mission's case inputs (templates -> value rule)


def model_inputs(config: CaseConfig) -> dict:
    """The case keys (``[i]`` templates) that are inputs of ``config``'s Mission -> value rule."""
    h = config_hash(config)
    if h not in _MODEL_INPUTS:
        from ..groups.mission import mission_names
        _MODEL_INPUTS[h] = mission_names(config)[0]
    return _MODEL_INPUTS[h]


def input_for_key(key: str, inputs: dict) -> str | None:
    """The ``[i]`` template of a case key that is a model input (set by the sweep driver on one
    problem), or None if the key changes the model's structure (the problem is rebuilt)."""
    t = names.template(key)
    return t if t in inputs else None


def _input_value(config: CaseConfig, template: str, rule) -> np.ndarray:
    """A model input's value in ``config``, in its key's units."""
    return np.atleast_1d(np.asarray(rule(config) if rule else names.input_value(config, template), float))


def _label(f) -> str:
    return f.label or f.name


# --------------------------------------------------------------------------- the plan
@dataclasses.dataclass(frozen=True)
class PlannedCase:
    """One case of the sweep: its id, position in the plan, row label and factor values."""
    case_id: str
    index: int
    label: str
    factors: dict  # factor label -> value (float, or str for categorical factors)


def _canonical(value: Any) -> Any:
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, float, np.floating, np.integer)):
        v = float(value)
        return float(f"{v:.12g}") if math.isfinite(v) else repr(v)
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_canonical(v) for v in value]
    return str(value)


def config_hash(config: CaseConfig) -> str:
    """Stable hash of everything in a config that changes results (not its [doe] or name)."""
    raw = to_dict(config)
    raw.pop("doe", None)
    raw.pop("case", None)
    blob = json.dumps(_canonical(raw), sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def case_id(factors: dict, base_hash: str, file_hashes: dict | None = None) -> str:
    """Stable id of a case: hash of its factor values and of the configuration swept.

    ``file_hashes`` maps a categorical case-file value to the hash of the config it loads,
    so editing a referenced file (or the DOE file's own case) gives new ids: stale records
    are then never mistaken for the new case.
    """
    items = {k: _canonical(v) for k, v in factors.items()}
    if file_hashes:
        items = {k: (f"{v}#{file_hashes[v]}" if isinstance(v, str) and v in file_hashes else v)
                 for k, v in items.items()}
    blob = json.dumps({"base": base_hash, "factors": items}, sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def _check_factors(doe) -> None:
    if not doe.factors:
        raise DoeError("doe.factors: a sweep needs at least one factor ([[doe.factors]] name = ...)")
    labels = [_label(f) for f in doe.factors]
    dup = {x for x in labels if labels.count(x) > 1}
    if dup:
        raise DoeError(f"doe.factors: duplicate factor name/label {sorted(dup)}")
    for i, f in enumerate(doe.factors):
        where = f"doe.factors[{i}] ({f.name})"
        if f.name in CATEGORICAL:
            if doe.generator == "latin_hypercube":
                raise DoeError(f"{where}: a categorical factor cannot be sampled by a Latin hypercube")
            if doe.generator != "list" and (not f.values or not all(isinstance(v, str) for v in f.values)):
                raise DoeError(f"{where}: a categorical factor needs `values`, a list of names / case files")
            continue
        if doe.generator == "list":
            continue
        if doe.generator == "full_factorial" and f.levels == 0:
            if not f.values:
                raise DoeError(f"{where}: give `values` or `levels` with `lower` and `upper`")
            if not all(isinstance(v, (int, float)) for v in f.values):
                raise DoeError(f"{where}: `values` of a numeric factor must be numbers")
            continue
        if doe.generator == "full_factorial" and f.levels == 1:
            raise DoeError(f"{where}: levels = 1 gives no sweep; use `values = [x]` for a fixed value")
        if not f.upper > f.lower:
            raise DoeError(f"{where}: needs lower < upper, got lower = {f.lower}, upper = {f.upper}")


def _generated_rows(doe) -> list[list]:
    """Factor values of every case, from OpenMDAO's generators (full factorial / LHS) or the list."""
    if doe.generator == "list":
        if not doe.cases:
            raise DoeError("doe.cases: generator = \"list\" needs [[doe.cases]] values = [...]")
        rows = []
        for j, c in enumerate(doe.cases):
            if len(c.values) != len(doe.factors):
                raise DoeError(f"doe.cases[{j}].values: {len(c.values)} values for "
                               f"{len(doe.factors)} factors ({', '.join(_label(f) for f in doe.factors)})")
            rows.append(list(c.values))
        return rows

    import openmdao.api as om
    # A throw-away problem whose design variables are the factors, so that the generators
    # work on factor space: a factor with explicit values is swept by its index.
    prob = om.Problem(reports=False)
    ivc = prob.model.add_subsystem("factors", om.IndepVarComp(), promotes=["*"])
    levels = {}
    for i, f in enumerate(doe.factors):
        name = f"f{i}"
        ivc.add_output(name, 0.0)
        if f.values and f.levels == 0:
            n = len(f.values)
            prob.model.add_design_var(name, lower=0.0, upper=max(n - 1, 1e-9))
            levels[name] = n
        else:
            prob.model.add_design_var(name, lower=f.lower, upper=f.upper)
            levels[name] = f.levels
    prob.setup(check=False)
    prob.final_setup()
    dvs = prob.model.get_design_vars(get_sizes=True)
    if doe.generator == "full_factorial":
        gen = om.FullFactorialGenerator(levels=levels)
    else:
        try:
            gen = om.LatinHypercubeGenerator(samples=doe.samples, seed=doe.seed)
        except RuntimeError as exc:  # pydoe missing
            raise DoeError(f"doe.generator = \"latin_hypercube\": {exc}") from None
    rows = []
    for case in gen(dvs, prob.model):
        by_name = {n: float(np.asarray(v).ravel()[0]) for n, v in case}
        row = []
        for i, f in enumerate(doe.factors):
            x = by_name[f"f{i}"]
            row.append(f.values[int(round(x))] if (f.values and f.levels == 0) else x)
        rows.append(row)
    return rows


def _referenced_files(doe, study_dir: Path, rows: list[list]) -> dict[str, str]:
    """Config hash of every case file named by a categorical factor value (for the case ids)."""
    out = {}
    for i, f in enumerate(doe.factors):
        if f.name not in CATEGORICAL:
            continue
        for row in rows:
            v = row[i]
            if isinstance(v, str) and v.endswith(".toml") and v not in out:
                try:
                    out[v] = config_hash(load_case(study_dir / v))
                except CaseError:  # a site file (a case file factor was checked before)
                    out[v] = "unreadable"  # its cases fail at set-up with the loader's message
    return out


def _lookup(config, dotted: str):
    """The value of a dotted case key in a config (AttributeError/IndexError if none)."""
    node: Any = config
    for part in dotted.replace("]", "").replace("[", ".").split("."):
        node = node[int(part)] if part.isdigit() else getattr(node, part)
    return node


def _check_factor_keys(config: CaseConfig, rows: list[list]) -> None:
    """Every factor against the case schema before any case runs (else a DoeError, exit 2).

    A factor must name an existing scalar key (a panel or steering step the case has) and
    its values must be numbers (whole numbers for an integer key). Values outside a key's
    range are left to each case, which then fails with the loader's message.
    """
    doe, study_dir = config.doe, _study_dir(config)
    bases = {"": config}
    for i, f in enumerate(doe.factors):
        if f.name == "case_file":  # the other factors apply to each referenced file
            bases = {}
            for v in dict.fromkeys(row[i] for row in rows):
                try:
                    bases[f" (in case file {v})"] = load_case(study_dir / str(v))
                except CaseError as exc:
                    raise DoeError(f"doe.factors[{i}] (case_file) = {v!r}: {exc}") from None
    for i, f in enumerate(doe.factors):
        if f.name in DERIVED or f.name in CATEGORICAL:
            continue
        where = f"doe.factors[{i}].name = {f.name!r}"
        for suffix, base in bases.items():
            try:
                current = _lookup(base, f.name)
            except (AttributeError, IndexError, ValueError):
                try:  # the loader's message: the nearest valid key, or the entries the case has
                    with_overrides(base, {f.name: 0.0})
                    reason = "not a case key"
                except CaseError as exc:
                    reason = str(exc)
                raise DoeError(f"{where}{suffix}: {reason}") from None
            if isinstance(current, (tuple, list)) or dataclasses.is_dataclass(current):
                raise DoeError(f"{where}{suffix}: names a table or an array; a factor is one number "
                               "(e.g. first_stage.wing.panels[0].span_m)")
            if isinstance(current, str) and current not in ("sso", "none"):
                raise DoeError(f"{where}{suffix}: a text key ({current!r}); a factor is a number, "
                               "or one of the categorical factors " + ", ".join(CATEGORICAL))
        for row in rows:
            v = row[i]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise DoeError(f"doe.factors[{i}] ({f.name}): value {v!r} is not a number")
            if isinstance(current, int) and not isinstance(current, bool) and not float(v).is_integer():
                raise DoeError(f"doe.factors[{i}] ({f.name}): value {v!r}: the key takes whole numbers")


def make_plan(config: CaseConfig) -> list[PlannedCase]:
    """Every case of the config's [doe] table, in generator order, with its stable id."""
    doe = config.doe
    _check_factors(doe)
    rows = _generated_rows(doe)
    _check_factor_keys(config, rows)
    study_dir = _study_dir(config)
    base = config_hash(config)
    files = _referenced_files(doe, study_dir, rows)
    plan, seen = [], set()
    for row in rows:
        factors = OrderedDict((_label(f), v) for f, v in zip(doe.factors, row))
        cid = case_id(factors, base, files)
        if cid in seen:
            continue  # a repeated case (e.g. listed twice) runs once
        seen.add(cid)
        label = ""
        if doe.generator == "list":
            label = doe.cases[rows.index(row)].label
        label = label or ", ".join(f"{k}={_fmt(v)}" for k, v in factors.items())
        plan.append(PlannedCase(cid, len(plan), label, dict(factors)))
    return plan


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _study_dir(config: CaseConfig) -> Path:
    return Path(config.source).parent if config.source else Path.cwd()


# --------------------------------------------------------------------------- case -> model
@dataclasses.dataclass
class ResolvedCase:
    """A planned case as the model sees it: the structure it is built with and its inputs."""
    planned: PlannedCase
    structure_key: str
    structure_config: CaseConfig | None
    inputs: dict  # case key template of a model input -> np.ndarray (in the key's units)
    error: str | None = None
    full_config: CaseConfig | None = None  # the case as one config (for `tsto run`, plots)


def _site(value: str, doe, study_dir: Path) -> dict:
    if value.endswith(".toml"):
        return to_dict(load_case(study_dir / value).mission.launch_site)
    for s in doe.sites:
        if s.name == value:
            return to_dict(s)
    known = ", ".join(repr(s.name) for s in doe.sites) or "none defined"
    raise DoeError(f"mission.launch_site = {value!r}: not a case file (.toml) nor a [[doe.sites]] "
                   f"name ({known})")


def resolve_case(config: CaseConfig, planned: PlannedCase) -> ResolvedCase:
    """Split a case into structural overrides (problem rebuilt) and model-input values."""
    doe, study_dir = config.doe, _study_dir(config)
    try:
        base = config
        values = {f.name: planned.factors[_label(f)] for f in doe.factors}
        if "case_file" in values:
            base = load_case(study_dir / values["case_file"])
        structural: dict[str, Any] = {}
        inputs_over: dict[str, Any] = {}
        model_in = model_inputs(base)
        panels = base.first_stage.wing.panels
        scale_span = scale_chord = 1.0
        for name, v in values.items():
            if name == "case_file":
                continue
            if name == "mission.launch_site":
                structural[name] = _site(v, doe, study_dir)
            elif name == "wing.aspect_ratio_factor":
                scale_span *= math.sqrt(_positive(name, v))
                scale_chord /= math.sqrt(_positive(name, v))
            elif name == "wing.area_factor":
                scale_span *= math.sqrt(_positive(name, v))
                scale_chord *= math.sqrt(_positive(name, v))
            elif isinstance(v, str):
                raise DoeError(f"factor {name} = {v!r}: a number is needed (only mission.launch_site "
                               "and case_file are categorical)")
            elif input_for_key(name, model_in):
                inputs_over[name] = float(v)
            else:
                structural[name] = float(v)
        if scale_span != 1.0 or scale_chord != 1.0:
            for i, p in enumerate(panels):  # explicit panel factors below win over the scaling
                inputs_over.setdefault(f"first_stage.wing.panels[{i}].span_m", p.span_m * scale_span)
                inputs_over.setdefault(f"first_stage.wing.panels[{i}].root_chord_m", p.root_chord_m * scale_chord)
                inputs_over.setdefault(f"first_stage.wing.panels[{i}].tip_chord_m", p.tip_chord_m * scale_chord)
        # Integer-valued keys (e.g. engine count) must reach the loader as int
        structural = {k: _as_case_value(base, k, v) for k, v in structural.items()}
        struct_cfg = with_overrides(base, structural) if structural else base
        # the full case config validates every value (ranges, names) with the loader's messages
        full_cfg = with_overrides(struct_cfg, inputs_over) if inputs_over else struct_cfg
        # every case of a structure group sets the same inputs (those any factor can touch)
        used = sorted({input_for_key(k, model_in) for k in inputs_over} | _doe_inputs(doe, model_in))
        inputs = {t: _input_value(full_cfg, t, model_in[t]) for t in used}
        skey = hashlib.sha1(json.dumps(_canonical({"file": values.get("case_file"), "over": structural}),
                                       sort_keys=True).encode()).hexdigest()[:10]
        return ResolvedCase(planned, skey, struct_cfg, inputs, full_config=full_cfg)
    except (CaseError, DoeError, KeyError, IndexError, TypeError) as exc:
        return ResolvedCase(planned, "error", None, {}, error=f"{type(exc).__name__}: {exc}")


def _doe_inputs(doe, model_in: dict) -> set[str]:
    """Model inputs (case key templates) that some factor of the sweep sets."""
    out = set()
    for f in doe.factors:
        if f.name in DERIVED:
            out |= {f"first_stage.wing.panels[i].{k}" for k in ("span_m", "root_chord_m", "tip_chord_m")}
        elif f.name not in CATEGORICAL and input_for_key(f.name, model_in):
            out.add(input_for_key(f.name, model_in))
    return out


def _positive(name, v):
    if isinstance(v, str):
        raise DoeError(f"factor {name} = {v!r}: must be a number > 0")
    return float(require_positive(f"factor {name}", v, error=DoeError))


def _as_case_value(config, dotted: str, value: float):
    try:
        node = _lookup(config, dotted)
    except (AttributeError, IndexError):
        return value  # unknown key: the loader reports it with the nearest valid key
    if isinstance(node, bool):
        return bool(value)
    if isinstance(node, int) and float(value).is_integer():
        return int(value)
    return value
