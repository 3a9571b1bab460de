"""Design-of-experiments sweeps over the mission model: `tsto doe CASE [--procs N]`.

A case file's ``[doe]`` table names the factors, the generator and the outputs. Built on
OpenMDAO: the plan comes from its generators (``FullFactorialGenerator``,
``LatinHypercubeGenerator`` -- needs the ``pydoe`` package -- or an explicit list), each
case runs through the driver of :mod:`tsto_mdo.drivers.doe_driver` and is recorded by an
``om.SqliteRecorder`` with its own success flag (OpenMDAO 3.45's ``om.DOEDriver`` records
every case as a success: docs/architecture.md).

Factors (``[[doe.factors]] name = ...``)
  * a scalar case key, dotted as in the case file: ``trajectory.staging_flight_path_angle_deg``,
    ``first_stage.propellant_mass_kg``, ``upper_stage.propellant_mass_kg``,
    ``first_stage.wing.panels[0].span_m`` / ``root_chord_m`` / ``tip_chord_m`` / ``le_sweep_deg``,
    ``upper_stage.steering[1].aoa_deg``, ``trajectory.boostback.reserve_fraction``,
    ``uncertainty.first_stage_dry_mass``, ``mission.launch_site.latitude_deg``,
    ``mission.payload_mass_kg`` ... Keys that are model inputs
    (:func:`.doe_plan.input_for_key`: the Mission's case inputs, asked of the model) are
    set by the driver on one problem (the [uncertainty] factors and the thrust quality factors
    among them); any other key (launch elevation, fuselage layout, ...) changes options of
    the model, so the problem
    is rebuilt per distinct value from ``with_overrides`` (cases are grouped so that each
    structure is built once). So is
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
it is applied to (:func:`.doe_plan.case_id`). Records live in ``OUT/records/`` (one
SQLite file per run attempt, structure group and MPI rank, with a JSON side file listing
the case ids in generator order); re-running the same command skips every case already recorded, so
an interrupted sweep (Ctrl-C, killed process, lost machine) finishes without losing or
repeating a case. ``--fresh`` discards the records. A case that failed for the machine
rather than the design (a missing package, an OSError, no memory:
:mod:`tsto_mdo.drivers.doe_failures`) is recorded as such and runs again on the next run.
A closed sweep whose optimizer is not installed is refused before its first point, as
`tsto optimize` refuses it (a CaseError, exit 2).

Parallel: ``--procs N`` re-launches the sweep under ``mpirun -n N``
(:mod:`tsto_mdo.drivers.doe_worker`). Each rank builds its own problems on
``MPI.COMM_SELF`` and runs its round-robin share of the pending cases (case i on rank
i % N, the distribution of OpenMDAO's ``DOEDriver(run_parallel=True)``, which would need
PETSc).

Where each part lives (none of these imports this module):
  * :mod:`tsto_mdo.drivers.doe_plan`: the plan (factor checks, generators, :func:`case_id`,
    :func:`make_plan`) and the split of a case into structure and model inputs
    (:func:`resolve_case`); :class:`DoeError`.
  * :mod:`tsto_mdo.drivers.doe_records`: the recorded outputs (``OUTPUTS``), the JSON side
    files and the reading of the SQLite records (:func:`read_records`).
  * :mod:`tsto_mdo.drivers.doe_parallel`: the ``mpirun`` re-launch and :func:`stop_orphans`;
    :class:`MpiRunError`. Each rank runs :mod:`tsto_mdo.drivers.doe_worker`.
  * :mod:`tsto_mdo.drivers.doe_report`: :class:`DoeResult`, results.csv and the text report.
  * :mod:`tsto_mdo.drivers.doe_close`: sweeps of closed designs (``each_case = "close"``).
  * :mod:`tsto_mdo.drivers.doe_driver`: the driver and recorder of one structure group's cases.
  * here: running the cases (:func:`run_group`, :func:`run_cases`), the
    progress bar and :func:`run_doe`, which ties the parts together.
"""
from __future__ import annotations

import os
import shutil
import sys
import time
from collections import OrderedDict
from pathlib import Path

from ..case import CaseConfig, CaseError, load_case
from .. import names
from ..outdir import output_lock
from .doe_parallel import _run_mpi, stop_orphans
from .doe_plan import PlannedCase, ResolvedCase, config_hash, make_plan, resolve_case
from .doe_records import OUTPUTS, _write_json_atomic, done_ids, read_records
from .doe_report import DoeResult, check_outputs, write_csv


# --------------------------------------------------------------------------- running
def _record_names() -> list[str]:
    return sorted({names.variable(k) for k in OUTPUTS})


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


def run_group(cases: list[ResolvedCase], sql_path: Path, *, comm=None, on_case=None) -> None:
    """Run cases of one structure, one recorded driver case each, to ``sql_path``
    (:class:`~tsto_mdo.drivers.doe_driver.SweepDriver`; ``comm``: the problem's communicator)."""
    from .doe_driver import OutcomeRecorder, SweepDriver
    config = cases[0].structure_config
    prob = _build_problem(config, comm)
    keys = sorted(cases[0].inputs)
    for key in keys:  # recorded with each case as its design variables, as a DOE records them
        prob.model.add_design_var(names.variable(key), units=names.units(key))
    driver = prob.driver = SweepDriver([[(names.variable(k), c.inputs[k], names.units(k)) for k in keys]
                                        for c in cases], on_case=on_case)
    ro = driver.recording_options
    ro["includes"] = _record_names()
    ro["record_inputs"] = True
    ro["record_outputs"] = True
    ro["record_desvars"] = True
    ro["record_objectives"] = ro["record_constraints"] = ro["record_responses"] = False
    driver.add_recorder(OutcomeRecorder(str(sql_path), record_viewer_data=False))
    prob.setup(check=False)
    prob.run_driver()
    prob.cleanup()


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
    if config.doe.each_case != "evaluate":  # one optimisation per point, not a sweep driver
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
    if config.doe.each_case != "evaluate":  # the optimizer of every point, as `tsto optimize` checks it
        from .doe_close import check_optimizers
        check_optimizers(config, plan, resolve_case)
    out = Path(out_dir)
    # one sweep per folder at a time (OutDirBusy otherwise); ranks an earlier, killed
    # launcher left running are stopped before the records are read
    with output_lock(out, f"tsto doe {config.source or config.case.name}"):
        stop_orphans(out)
        return _sweep(config, plan, outputs, out, t0, procs=procs, fresh=fresh, hostfile=hostfile,
                      limit=limit, progress=progress, plots=plots, mpirun_args=mpirun_args)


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
    done = done_ids(read_records(records))  # an environment failure's case runs again
    pending = [p for p in plan if p.case_id not in done]
    already = len(plan) - len(pending)
    if limit is not None:
        pending = pending[:max(limit, 0)]
    bar = Progress(len(pending), already=already, enabled=progress and bool(pending))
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
