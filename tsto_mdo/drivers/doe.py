"""Design-of-experiments sweeps over the mission model: `tsto doe CASE [--procs N]`.

A case file's ``[doe]`` table names the factors, the generator and the outputs. Built on
OpenMDAO: the plan comes from its generators (``FullFactorialGenerator``,
``LatinHypercubeGenerator`` -- needs the ``pydoe`` package -- or an explicit list), each
case runs through an ``om.DOEDriver`` with a ``ListGenerator`` and is recorded by an
``om.SqliteRecorder``.

Factors (``[[doe.factors]] name = ...``)
  * a scalar case key, dotted as in the case file: ``trajectory.staging_flight_path_angle_deg``,
    ``first_stage.propellant_mass_kg``, ``upper_stage.propellant_mass_kg``,
    ``first_stage.wing.panels[0].span_m`` / ``root_chord_m`` / ``tip_chord_m`` / ``le_sweep_deg``,
    ``upper_stage.steering[1].aoa_deg``, ``trajectory.boostback.reserve_fraction``,
    ``uncertainty.first_stage_dry_mass``, ``mission.launch_site.latitude_deg``,
    ``mission.payload_mass_kg`` ... Keys that are model inputs (:func:`input_for_key`: the
    Mission's case inputs, asked of the model) are set by the DOEDriver on one problem;
    any other key (launch elevation, the drag uncertainty factors, fuselage layout, ...)
    changes options of the model, so the problem is rebuilt per distinct value from
    ``with_overrides`` (cases are grouped so that each structure is built once). So is
    ``upper_stage.steering[i].end_flight_path_angle_deg``: whether a step ends on an angle
    at all is an option of the upper-stage component.
  * ``wing.aspect_ratio_factor`` f: every panel's span x sqrt(f) and root/tip chords
    / sqrt(f), so the wing area and every LE sweep stay fixed and AR becomes f AR (thesis 4.2.1).
  * ``wing.area_factor`` f: every panel's span and chords x sqrt(f): S becomes f S at fixed
    AR and sweeps (thesis 4.2.2). Both factors scale the panels of the case being swept.
  * ``mission.launch_site`` (categorical): values are names of ``[[doe.sites]]`` tables or
    case files (``.toml``, relative to the DOE file) whose launch site is taken.
  * ``case_file`` (categorical): values are case files (relative to the DOE file); the case
    is built from that file instead of the DOE file (its own [doe] table is ignored), then
    the other factors are applied to it.

Every case is identified by a stable hash of its factor values and of the configuration
it is applied to (:func:`case_id`). Records live in ``OUT/records/`` (one SQLite file per
run attempt, structure group and MPI rank, with a JSON side file listing the case ids
in generator order); re-running the same command skips every case already recorded, so
an interrupted sweep (Ctrl-C, killed process, lost machine) finishes without losing or
repeating a case. ``--fresh`` discards the records.

Parallel: ``--procs N`` re-launches the sweep under ``mpirun -n N``
(:mod:`tsto_mdo.drivers.doe_worker`). Each rank builds its own problems on
``MPI.COMM_SELF`` and runs its round-robin share of the pending cases; when petsc4py is
importable, OpenMDAO's own ``run_parallel=True`` distribution is used instead.
"""
from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import json
import math
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from ..case import CaseConfig, CaseError, load_case, to_dict, with_overrides
from ..components.errors import discipline_from_traceback
from .. import names
from ..groups.mission import DISCIPLINES
from ..reporting.mission_summary import keys_by_discipline
from ..outdir import atomic_write_text, output_lock
from ..physics.checks import require_positive
from . import processes


class DoeError(ValueError):
    """A [doe] table that cannot be run; the message names the key and what is allowed."""


class MpiRunError(RuntimeError):
    """mpirun or a rank failed (not a case: those are recorded); the message holds its log's tail."""


# --------------------------------------------------------------------------- outputs
# Recorded quantities: every summary key (Contract 2) the model computes, each read from the
# variable its key names (tsto_mdo.names), by the discipline that computes it
OUTPUT_DISCIPLINES: dict[str, str] = {key: d for d, keys in keys_by_discipline().items() for key in keys}
OUTPUTS = tuple(OUTPUT_DISCIPLINES)
DEFAULT_OUTPUTS = (
    "staging.velocity_m_s", "first_stage.delta_v_m_s.aerodynamic_loss",
    "first_stage.dry_mass_kg", "upper_stage.delta_v_m_s.total",
    "upper_stage.propellant_remaining_kg", "return.effective_gliding_range_km",
    "return.downrange_at_landing_km", "return.peak_heat_flux_kW_m2",
)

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
    """The ``[i]`` template of a case key that is a model input (set by the DOEDriver on one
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


# --------------------------------------------------------------------------- running
class _SweepDriver:
    """Factory of a DOEDriver subclass (OpenMDAO imported lazily)."""

    @staticmethod
    def make(generator, on_case=None, **options):
        import openmdao.api as om

        class SweepDriver(om.DOEDriver):
            """DOEDriver that reports each case and never records an interrupted one.

            OpenMDAO's recording context records on exit even when a KeyboardInterrupt
            unwinds it, with the previous case's success flag: that would store a
            half-computed case as done, so an interrupt suppresses that record and the case
            re-runs on resume.
            """

            def _run_solve_nonlinear(self):
                try:
                    return super()._run_solve_nonlinear()
                except Exception:
                    raise
                except BaseException:
                    self._sweep_interrupted = True
                    raise

            def record_iteration(self):
                if getattr(self, "_sweep_interrupted", False):
                    return
                super().record_iteration()

            def _get_recorder_metadata(self, case_name):
                # OpenMDAO 3.45's DOEDriver no longer passes its success flag and message to
                # the recorder (every case would read success=1): put them back
                meta = super()._get_recorder_metadata(case_name)
                meta.update(getattr(self, "_metadata", None) or {})
                return meta

            def run(self):
                # the model's state right after set-up: every case starts from it, so that a
                # case's result does not depend on which cases ran before it on this process
                # (the nonlinear solvers start from the current outputs)
                self._sweep_start = self._problem().model._outputs.asarray().copy()
                return super().run()

            def _run_case(self, case):
                self._problem().model._outputs.set_val(self._sweep_start)
                super()._run_case(case)
                if on_case is not None:
                    on_case(bool(self._metadata.get("success", 0)))

        return SweepDriver(generator, **options)


def _record_names() -> list[str]:
    return sorted({names.variable(names.SUMMARY_ECHOES.get(k, k)) for k in OUTPUTS})


def _build_problem(config: CaseConfig, comm=None):
    import openmdao.api as om

    from ..groups.mission import Mission
    kwargs = {"comm": comm} if comm is not None else {}
    return om.Problem(model=Mission(config=config), reports=False, **kwargs)


def _group(resolved: list[ResolvedCase]) -> "OrderedDict[str, list[ResolvedCase]]":
    groups: OrderedDict[str, list[ResolvedCase]] = OrderedDict()
    for r in resolved:
        groups.setdefault(r.structure_key, []).append(r)
    return groups


def run_group(cases: list[ResolvedCase], sql_path: Path, *, comm=None, parallel: bool = False,
              on_case=None) -> None:
    """Run cases of one structure through a DOEDriver(ListGenerator), recorded to ``sql_path``.

    ``parallel``: OpenMDAO's ``run_parallel=True`` on ``comm`` (needs petsc4py); the cases
    are then spread over the ranks by OpenMDAO (case i on rank i % size).
    """
    import openmdao.api as om
    config = cases[0].structure_config
    prob = _build_problem(config, comm)
    keys = sorted(cases[0].inputs)
    for key in keys:
        prob.model.add_design_var(names.variable(key), units=names.units(key))
    generator = om.ListGenerator([[(names.variable(k), c.inputs[k]) for k in keys] for c in cases])
    options = {"run_parallel": True, "procs_per_model": 1} if parallel else {}
    driver = prob.driver = _SweepDriver.make(generator, on_case=on_case, **options)
    ro = driver.recording_options
    ro["includes"] = _record_names()
    ro["record_inputs"] = True
    ro["record_outputs"] = True
    ro["record_desvars"] = True
    ro["record_objectives"] = ro["record_constraints"] = ro["record_responses"] = False
    driver.add_recorder(om.SqliteRecorder(str(sql_path), record_viewer_data=False))
    prob.setup(check=False)
    prob.run_driver()
    prob.cleanup()


def _write_json_atomic(path: Path, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=1))


def run_cases(config: CaseConfig, planned: list[PlannedCase], records: Path, attempt: str, *,
              rank: int = 0, size: int = 1, comm=None, on_case=None, on_setup_failure=None) -> list[ResolvedCase]:
    """Run this rank's cases (the whole list in serial), one recorded DOE per structure group.

    Returns the cases that could not even be set up (bad factor value, missing case
    file): they are reported as failed but not recorded, so a resume retries them.
    """
    records.mkdir(parents=True, exist_ok=True)
    resolved = [resolve_case(config, p) for p in planned]
    failed_setup = [r for r in resolved if r.error]
    for r in failed_setup:
        if on_setup_failure:
            on_setup_failure(r)
    if config.doe.each_case != "evaluate":  # one optimisation per point, not a DOEDriver
        from .doe_close import closure_guidance, run_closed_cases
        run_closed_cases([r for r in resolved if not r.error], records, attempt, rank=rank, on_case=on_case,
                         comm=comm, guidance=closure_guidance(config.doe), outputs=tuple(OUTPUTS))
        return failed_setup
    for g, (skey, cases) in enumerate(_group([r for r in resolved if not r.error]).items()):
        stem = f"{attempt}-g{g:03d}-{skey}-r{rank}"
        sql = records / f"{stem}.sql"
        # the side file is written before the cases run: record k of the SQLite file is
        # the k-th id, whatever point the run is stopped at
        _write_json_atomic(records / f"{stem}.json",
                           {"ids": [c.planned.case_id for c in cases], "mode": "serial",
                            "files": [sql.name]})
        try:
            run_group(cases, sql, comm=comm, on_case=on_case)
        except (CaseError, ValueError, RuntimeError) as exc:  # a structure that cannot be set up
            msg = f"set-up failed: {type(exc).__name__}: {exc}"
            for c in cases:
                c.error = msg
                failed_setup.append(c)
                if on_setup_failure:
                    on_setup_failure(c)
    return failed_setup


def run_cases_parallel(config: CaseConfig, planned: list[PlannedCase], records: Path, attempt: str,
                       comm) -> None:
    """All ranks together, OpenMDAO's run_parallel=True (used when petsc4py is importable)."""
    resolved = [resolve_case(config, p) for p in planned]
    for g, (skey, cases) in enumerate(_group([r for r in resolved if not r.error]).items()):
        stem = f"{attempt}-g{g:03d}-{skey}-par"
        sql = records / f"{stem}.sql"
        if comm.rank == 0:
            _write_json_atomic(records / f"{stem}.json",
                               {"ids": [c.planned.case_id for c in cases], "mode": "parallel",
                                "size": comm.size, "files": [f"{sql.name}_{r}" for r in range(comm.size)]})
        comm.Barrier()
        run_group(cases, sql, comm=comm, parallel=True)


# --------------------------------------------------------------------------- reading records
@dataclasses.dataclass
class CaseRecord:
    case_id: str
    success: bool
    message: str
    outputs: dict  # OUTPUTS name -> float (NaN where not computed)
    source: str  # the SQLite (or closed-point JSON) file it came from
    extra: dict = dataclasses.field(default_factory=dict)  # closure.* columns of a closed sweep


def short_message(msg: str) -> str:
    """The reason of a recorded failure: the exception line of OpenMDAO's traceback."""
    lines = [ln.strip() for ln in (msg or "").strip().splitlines() if ln.strip()]
    for ln in reversed(lines):
        if re.match(r"^[\w.]*(Error|Exception|Interrupt)\b", ln) or "Error:" in ln:
            return re.sub(r"^openmdao\.core\.analysis_error\.", "", ln)
    return lines[-1] if lines else ""


_PARTS = ("input",) + DISCIPLINES  # the model's execution order


def _valid_parts(success: bool, msg: str) -> tuple[str, ...]:
    """Model parts whose recorded outputs belong to the case.

    After a failure, the parts that ran before the failing one hold this case's values; the
    failing part and those after it hold the previous case's (stale), so they are dropped.
    The failing discipline is the type of the recorded error (a DisciplineAnalysisError);
    any other failure (a solver's, say) keeps only the inputs.
    """
    if success:
        return _PARTS
    discipline = discipline_from_traceback(msg)
    if discipline is None:
        return _PARTS[:1]
    return _PARTS[:_PARTS.index(discipline)]


def _parse_counter(name: str) -> int:
    return int(name.rsplit("|", 1)[1])


def read_records(records: Path) -> dict[str, CaseRecord]:
    """Every recorded case in ``records`` (all attempts, groups and ranks), by case id."""
    import openmdao.api as om
    out: dict[str, CaseRecord] = {}
    if not records.is_dir():
        return out
    for side in sorted(records.glob("*.json")):
        try:
            meta = json.loads(side.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        ids, size = meta["ids"], meta.get("size", 1)
        for r, fname in enumerate(meta["files"]):
            path = records / fname
            if not path.is_file():
                continue
            try:
                reader = om.CaseReader(str(path))
                case_names = reader.list_cases("driver", recurse=False, out_stream=None)
            except Exception:  # a file cut short before its metadata: it holds no case
                continue
            for name in case_names:
                k = _parse_counter(name)
                idx = k if meta.get("mode") != "parallel" else r + k * size
                if idx >= len(ids):
                    continue
                cid = ids[idx]
                if cid in out:
                    continue  # first record wins (a duplicate cannot arise unless two runs race)
                case = reader.get_case(name)
                ok = bool(case.success)
                valid = _valid_parts(ok, case.msg)
                vals = {}
                for key, part in OUTPUT_DISCIPLINES.items():
                    source = names.SUMMARY_ECHOES.get(key, key)
                    # a key that echoes a model input is valid in every record, even a failed one
                    part = part if names.variable(source) in case.outputs else "input"
                    try:
                        vals[key] = (float(np.asarray(case.get_val(names.variable(source),
                                                                   units=names.units(key))).ravel()[0])
                                     if part in valid else math.nan)
                    except (KeyError, RuntimeError, ValueError, TypeError):
                        vals[key] = math.nan
                out[cid] = CaseRecord(cid, ok, "" if ok else short_message(case.msg), vals, path.name)
    from .doe_close import read_closed_records
    for cid, rec in read_closed_records(records).items():
        if cid not in out:
            vals = {k: float(rec["outputs"].get(k, math.nan)) for k in OUTPUTS}
            out[cid] = CaseRecord(cid, bool(rec["success"]), rec["message"], vals, "closed", rec["extra"])
    return out


def count_recorded(records: Path, attempt: str) -> tuple[int, int]:
    """(cases recorded, of which failed) by one attempt, read straight from SQLite (progress)."""
    done = failed = 0
    for path in records.glob(f"{attempt}-*.sql*"):
        if path.suffix == ".json" or path.name.endswith("_meta"):
            continue
        try:
            con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=0.2)
            try:
                rows = con.execute("SELECT success FROM driver_iterations").fetchall()
            finally:
                con.close()
        except sqlite3.Error:
            continue
        done += len(rows)
        failed += sum(1 for (s,) in rows if not s)
    from .doe_close import count_closed
    closed_done, closed_failed = count_closed(records, attempt)
    return done + closed_done, failed + closed_failed


# --------------------------------------------------------------------------- progress
class Progress:
    """One-line progress bar on stderr: done / failed / remaining and an ETA."""

    def __init__(self, total: int, *, already: int = 0, stream=None, enabled: bool = True, width: int = 28):
        self.total, self.already, self.width = total, already, width
        self.done = self.failed = 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self._last = 0.0

    def update(self, done: int | None = None, failed: int | None = None, *, force: bool = False):
        if done is not None:
            self.done = done
        if failed is not None:
            self.failed = failed
        now = time.perf_counter()
        if not self.enabled or (not force and now - self._last < 0.2):
            return
        self._last = now
        self.stream.write("\r" + self.line(now) + "\033[K")
        self.stream.flush()

    def case_done(self, success: bool):
        self.update(self.done + 1, self.failed + (0 if success else 1))

    def line(self, now: float | None = None) -> str:
        now = time.perf_counter() if now is None else now
        remaining = max(self.total - self.done, 0)
        elapsed = now - self.t0
        rate = self.done / elapsed if elapsed > 0 and self.done else 0.0
        eta = f"{remaining / rate:5.0f} s" if rate > 0 else "    ? s"
        frac = (self.already + self.done) / max(self.already + self.total, 1)
        bar = "#" * int(round(frac * self.width))
        return (f"[{bar:<{self.width}}] {self.done}/{self.total} done ({self.failed} failed), "
                f"{remaining} remaining, ETA {eta}" + (f"  [{self.already} from earlier runs]" if self.already else ""))

    def close(self):
        if self.enabled:
            self.update(force=True)
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------- the sweep
@dataclasses.dataclass
class DoeResult:
    plan: list[PlannedCase]
    records: dict[str, CaseRecord]
    setup_failures: dict[str, str]  # case id -> reason (not recorded; retried on resume)
    out_dir: Path
    csv_path: Path | None = None
    plots: list[Path] = dataclasses.field(default_factory=list)
    outputs: tuple[str, ...] = DEFAULT_OUTPUTS
    wall_time_s: float = 0.0
    ran: int = 0  # cases run by this call
    source: str = ""  # the DOE case file
    best: dict | None = None  # closed sweep: the best closed point, re-run (label, PMF, summary path)

    @property
    def n_ok(self) -> int:
        return sum(1 for p in self.plan if p.case_id in self.records and self.records[p.case_id].success)

    @property
    def n_failed(self) -> int:
        return sum(1 for p in self.plan if (p.case_id in self.records and not self.records[p.case_id].success)
                   or p.case_id in self.setup_failures)

    @property
    def n_missing(self) -> int:
        return sum(1 for p in self.plan if p.case_id not in self.records and p.case_id not in self.setup_failures)

    def rows(self) -> list[dict]:
        """One dict per planned case: label, factors, status, message, every output."""
        out = []
        for p in self.plan:
            rec = self.records.get(p.case_id)
            row = {"case_id": p.case_id, "label": p.label, **p.factors}
            if rec is not None:
                row["status"] = "ok" if rec.success else "failed"
                row["message"] = rec.message
                row.update(rec.outputs)
                row.update(rec.extra)
            else:
                row["status"] = "failed" if p.case_id in self.setup_failures else "missing"
                row["message"] = self.setup_failures.get(p.case_id, "")
                row.update({k: math.nan for k in OUTPUTS})
            out.append(row)
        return out

    def value(self, label: str, output: str) -> float:
        for row in self.rows():
            if row["label"] == label:
                return row[output]
        raise KeyError(f"no case labelled {label!r} in the sweep")


def check_outputs(wanted) -> tuple[str, ...]:
    wanted = tuple(wanted) or DEFAULT_OUTPUTS
    bad = [n for n in wanted if n not in OUTPUTS]
    if bad:
        import difflib
        hints = [f"{b!r} (did you mean {difflib.get_close_matches(b, OUTPUTS, n=1)[0]!r}?)"
                 if difflib.get_close_matches(b, OUTPUTS, n=1) else repr(b) for b in bad]
        raise DoeError(f"doe.outputs: unknown {', '.join(hints)}; allowed: {', '.join(OUTPUTS)}")
    return wanted


def write_csv(result: DoeResult, path: Path) -> Path:
    """results.csv: one row per case -- id, label, factor values, status, message, outputs."""
    factor_cols = list(result.plan[0].factors) if result.plan else []
    out_cols = list(result.outputs) + [k for k in OUTPUTS if k not in result.outputs]
    rows = result.rows()
    closure_cols = list(dict.fromkeys(k for row in rows for k in row if k.startswith("closure.")))
    cols = ["case_id", "label", *factor_cols, "status", "message", *closure_cols, *out_cols]
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else
                            (repr(v) if isinstance(v, float) else v)) for k, v in row.items()})
    os.replace(tmp, path)
    return path


def _mpirun_command(procs: int, hostfile: str | None, extra: tuple[str, ...] = ()) -> list[str]:
    mpirun = shutil.which("mpirun") or shutil.which("mpiexec")
    if mpirun is None:
        raise DoeError("--procs needs MPI: `mpirun` was not found (install OpenMPI, e.g. "
                       "`apt-get install openmpi-bin libopenmpi-dev`, and `pip install mpi4py`)")
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        raise DoeError("--procs needs mpi4py in this Python: `pip install 'tsto-mdo[mpi]'`") from None
    cmd = [mpirun, "-n", str(procs)]
    if hostfile:
        cmd += ["--hostfile", str(hostfile)]
    elif "open" in _mpi_vendor(mpirun):
        # one machine: allow more ranks than OpenMPI counts slots (physical cores)
        cmd += ["--oversubscribe"]
    return cmd + list(extra)


def _mpi_vendor(mpirun: str) -> str:
    try:
        return subprocess.run([mpirun, "--version"], capture_output=True, text=True, timeout=20).stdout.lower()
    except (OSError, subprocess.SubprocessError):
        return ""


def mpi_env() -> dict:
    env = dict(os.environ)
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # OpenMPI refuses root without these
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    return env


def _new_attempt() -> str:
    """Unique per run (SqliteRecorder deletes an existing file of the same name)."""
    import uuid
    return time.strftime("%Y%m%dT%H%M%S") + f"-{os.getpid()}-{uuid.uuid4().hex[:6]}"


def run_doe(path_or_config, out_dir: str | Path, *, procs: int = 1, fresh: bool = False,
            hostfile: str | None = None, limit: int | None = None, progress: bool = True,
            plots: bool = True, mpirun_args: tuple[str, ...] = ()) -> DoeResult:
    """Run (or resume) the sweep of a case's [doe] table; write results.csv and plots.

    ``limit``: run at most that many of the pending cases (then stop as an interrupted
    sweep would). ``fresh``: discard earlier records first.
    """
    t0 = time.perf_counter()
    config = path_or_config if isinstance(path_or_config, CaseConfig) else load_case(path_or_config)
    outputs = check_outputs(config.doe.outputs)
    plan = make_plan(config)
    out = Path(out_dir)
    # one sweep per folder at a time (OutDirBusy otherwise); ranks an earlier, killed
    # launcher left running are stopped before the records are read
    with output_lock(out, f"tsto doe {config.source or config.case.name}"):
        stop_orphans(out)
        return _sweep(config, plan, outputs, out, t0, procs=procs, fresh=fresh, hostfile=hostfile,
                      limit=limit, progress=progress, plots=plots, mpirun_args=mpirun_args)


def stop_orphans(out: Path, grace_s: float = 10.0) -> list[int]:
    """Stop the MPI ranks of earlier sweeps of ``out`` and remove their stale files.

    Called with the folder's lock held, so the launcher of every earlier attempt is gone;
    its ranks (``worker-*.json``, written by each rank) may survive it if it was killed
    with ``kill -9``. They get SIGTERM, then SIGKILL after ``grace_s``, so that no case is
    computed twice. Returns the pids stopped.
    """
    alive = []
    for f in out.glob("worker-*.json"):
        try:
            info = json.loads(f.read_text())
        except (OSError, ValueError):
            info = {}
        if info and processes.is_running(info):
            alive.append(info)
        elif info and info.get("host") != processes.hostname():
            print(f"tsto doe: warning: rank pid {info.get('pid')} of an earlier sweep of {out} ran on "
                  f"{info.get('host')} and cannot be checked from here", file=sys.stderr)
    for info in alive:
        with contextlib.suppress(OSError):
            os.kill(info["pid"], signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while any(processes.is_running(i) for i in alive) and time.monotonic() < deadline:
        time.sleep(0.1)
    for info in alive:
        if processes.is_running(info):
            with contextlib.suppress(OSError):
                os.kill(info["pid"], signal.SIGKILL)
    if alive:
        print(f"tsto doe: stopped {len(alive)} rank(s) of an earlier sweep of {out} left running "
              f"(pid {', '.join(str(i['pid']) for i in alive)})", file=sys.stderr)
    # their job files, failure lists and half-written temporary files are stale now
    for pattern in ("worker-*.json", "pending-*.json", "setup-failures-*.json", ".*.tmp", "records/.*.tmp"):
        for f in out.glob(pattern):
            f.unlink(missing_ok=True)
    return [i["pid"] for i in alive]


def _sweep(config, plan, outputs, out: Path, t0: float, *, procs, fresh, hostfile, limit, progress,
           plots, mpirun_args) -> DoeResult:
    records = out / "records"
    if fresh and records.exists():
        shutil.rmtree(records)
    records.mkdir(parents=True, exist_ok=True)
    _write_json_atomic(out / "sweep.json", {
        "case": config.case.name, "source": config.source, "base_hash": config_hash(config),
        "generator": config.doe.generator,
        "plan": [{"case_id": p.case_id, "label": p.label, "factors": p.factors} for p in plan]})
    done = read_records(records)
    pending = [p for p in plan if p.case_id not in done]
    if limit is not None:
        pending = pending[:max(limit, 0)]
    bar = Progress(len(pending), already=len(plan) - len([p for p in plan if p.case_id not in done]),
                   enabled=progress and bool(pending))
    setup_failures: dict[str, str] = {}
    attempt = _new_attempt()
    interrupted = False
    try:
        if pending and procs <= 1:
            def on_fail(r):
                setup_failures[r.planned.case_id] = r.error
                bar.case_done(False)
            run_cases(config, pending, records, attempt, on_case=bar.case_done, on_setup_failure=on_fail)
        elif pending:
            setup_failures.update(_run_mpi(config, out, pending, attempt, procs, hostfile, mpirun_args, bar))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    result = DoeResult(plan, read_records(records), setup_failures, out, outputs=outputs,
                       wall_time_s=time.perf_counter() - t0, ran=len(pending), source=config.source)
    result.csv_path = write_csv(result, out / "results.csv")
    if config.doe.each_case != "evaluate" and not interrupted:
        from .doe_close import rerun_best
        result.best = rerun_best(config, result, out / "best", resolve_case)
    if plots and not interrupted:
        from ..reporting.doe_plots import plot_doe
        result.plots = plot_doe(result, config, out / "plots")
    if interrupted:
        raise KeyboardInterrupt(f"sweep interrupted: {len(result.records)} of {len(plan)} cases "
                                f"recorded in {records}; re-run the same command to finish it")
    return result


def _run_mpi(config, out: Path, pending, attempt, procs, hostfile, mpirun_args, bar) -> dict:
    """Re-launch the sweep of ``pending`` under mpirun; poll the ranks' SQLite files for progress."""
    records = out / "records"
    job = out / f"pending-{attempt}.json"
    _write_json_atomic(job, {"source": config.source, "attempt": attempt,
                             "raw_config": to_dict(config) if not config.source else None,
                             "cases": [dataclasses.asdict(p) for p in pending],
                             # each rank exits when this process is gone (processes.watch_parent)
                             "parent": processes.process_info(os.getpid())})
    cmd = _mpirun_command(procs, hostfile, tuple(mpirun_args)) + [
        sys.executable, "-m", "tsto_mdo.drivers.doe_worker", str(out), attempt]
    proc = subprocess.Popen(cmd, env=mpi_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=processes.die_with_parent(os.getpid()))
    log = out / f"mpirun-{attempt}.log"
    try:
        import threading
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
        reader.start()
        while proc.poll() is None:
            bar.update(*count_recorded(records, attempt))
            time.sleep(0.25)
        reader.join(timeout=5)
        bar.update(*count_recorded(records, attempt), force=True)
        log.write_text("".join(lines))
    except KeyboardInterrupt:
        proc.send_signal(signal.SIGINT)  # mpirun forwards it to the ranks
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
        raise
    finally:
        job.unlink(missing_ok=True)
    failures_file = out / f"setup-failures-{attempt}.json"
    failures = {}
    for f in out.glob(f"setup-failures-{attempt}-r*.json"):
        failures.update(json.loads(f.read_text()))
        f.unlink()
    failures_file.unlink(missing_ok=True)
    if proc.returncode != 0:
        tail = "".join(lines[-30:])
        raise MpiRunError(f"mpirun exited with status {proc.returncode} (log: {log}):\n{tail}")
    return failures


def report(result: DoeResult) -> str:
    """A short text summary of a sweep (printed by `tsto doe`)."""
    lines = [f"DOE: {len(result.plan)} cases: {result.n_ok} ok, {result.n_failed} failed, "
             f"{result.n_missing} not run; {result.ran} run now in {result.wall_time_s:.1f} s"]
    for row in result.rows():
        if row["status"] != "ok":
            lines.append(f"  {row['status']:7s} {row['label']}: {row['message']}")
    if result.best:
        b = result.best
        lines.append(f"best closed point: {b['label']} (PMF {b['propellant_mass_fraction']:.5f}), "
                     f"re-run in {b['out_dir']}")
    if result.csv_path:
        lines.append(f"results: {result.csv_path}")
    if result.plots:
        lines.append(f"plots:   {len(result.plots)} PNG in {result.plots[0].parent}")
    return "\n".join(lines)
