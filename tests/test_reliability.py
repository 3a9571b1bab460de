"""Bad input and concurrent use, interrupted runs: every bad input a sentence with exit 2 and no
traceback, one writer per output folder, atomic summary/CSV files, no stale sweep files."""
from __future__ import annotations

import json
import re
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tsto_mdo import outdir
from tsto_mdo.case import CaseError, load_case
from tsto_mdo.cli import main as cli_main
from tsto_mdo.outdir import LOCK_NAME, OutDirBusy, OutDirError, atomic_write, atomic_write_text, output_lock

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / "cases" / "baseline.toml"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
COMMANDS = ("run", "doe", "optimize", "close", "aero", "vehicle", "n2")


def tsto(*args, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    """The real entry point, as a user runs it."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "tsto_mdo.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=cwd)


def _case(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'extends = "{BASELINE.as_posix()}"\n[case]\nname = "{name}"\n' + text)
    return path


ONE_CASE_DOE = """
[doe]
generator = "list"
[[doe.factors]]
name = "trajectory.staging_flight_path_angle_deg"
[[doe.cases]]
values = [70.0]
"""


# bad case files run through the command line, each a sentence with exit 2: the probes of
# tests/bad_inputs/ (tests/test_bad_input_corpus.py)


def test_non_utf8_case_files_name_the_file(tmp_path):
    latin = tmp_path / "latin1.toml"
    latin.write_bytes(f'extends = "{BASELINE.as_posix()}"\n[case]\nname = "caf'.encode() + b'\xe9"\n')
    proc = tsto("run", latin, "--out", tmp_path / "o1")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "latin1.toml" in proc.stderr and "not UTF-8" in proc.stderr and "line 3" in proc.stderr
    # the same in a file the case extends: both files are named
    parent = tmp_path / "parent.toml"
    parent.write_bytes(b'[case]\nname = "x\xff"\n')
    child = tmp_path / "child.toml"
    child.write_text('extends = "parent.toml"\n')
    proc = tsto("vehicle", child, "--out", tmp_path / "o2")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "parent.toml (extended from" in proc.stderr and "child.toml" in proc.stderr
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()
    # UTF-8 with a byte-order mark (Windows editors) is UTF-8
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + f'extends = "{BASELINE.as_posix()}"\n[case]\nname = "caf\u00e9"\n'.encode())
    assert load_case(bom).case.name == "caf\u00e9"


def test_unreadable_case_file_names_the_file(tmp_path, monkeypatch, capsys):
    case = _case(tmp_path, "locked", "")
    real = Path.read_bytes

    def denied(self):
        if self.name == "locked.toml":
            raise PermissionError(13, "Permission denied", str(self))
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", denied)  # root reads a chmod 000 file anyway
    assert cli_main(["run", str(case), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "locked.toml: cannot be read: Permission denied" in err


@pytest.mark.skipif(IS_ROOT, reason="root reads a chmod 000 file")
def test_unreadable_case_file_through_the_entry_point(tmp_path):
    case = _case(tmp_path, "locked", "")
    case.chmod(0)
    proc = tsto("run", case, "--out", tmp_path / "o")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "cannot be read" in proc.stderr


def test_folder_given_as_case_file(tmp_path):
    proc = tsto("run", tmp_path, "--out", tmp_path / "o")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert f"{tmp_path.resolve()} is a folder, not a case file" in proc.stderr


def test_vspaero_without_openvsp_refused_before_anything_is_written(tmp_path, monkeypatch, capsys):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "openvsp" else real(name, *a))
    case = _case(tmp_path, "vsp", '[aero]\nbackend = "vspaero"\n')
    for command in ("aero", "run"):
        assert cli_main([command, str(case), "--out", str(tmp_path / command)]) == 2
        err = capsys.readouterr().err
        assert "aero.backend = 'vspaero'" in err and "openvsp.org" in err
        assert not (tmp_path / command).exists()


# ------------------------------------------------------------------ bad --out, every command
def _source(tmp_path: Path, command: str) -> Path:
    if command == "doe":
        return _case(tmp_path, "one", ONE_CASE_DOE)
    return ROOT / "cases" / ("optimize_baseline.toml" if command == "optimize" else "baseline.toml")


def _bad_outs(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """--out values that cannot be used: path -> phrase of the message."""
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    outs = {"existing_file": (a_file, "is an existing file, not a folder"),
            "under_a_file": (a_file / "sub", "a part of the path is a file")}
    if Path("/sys/kernel").is_dir():  # sysfs: a read-only file system, even for root
        outs["sys_new"] = (Path("/sys/kernel/tsto-out"), "cannot be created")
        outs["sys_existing"] = (Path("/sys/kernel"), "is not writable")
    if not IS_ROOT:
        ro = tmp_path / "read_only"
        ro.mkdir()
        ro.chmod(0o555)
        outs["read_only"] = (ro, "is not writable")
    return outs


@pytest.mark.parametrize("command", COMMANDS)
def test_bad_out_folder_exit_2_for_every_command(tmp_path, command):
    for kind, (out, phrase) in _bad_outs(tmp_path).items():
        proc = tsto(command, _source(tmp_path, command), "--out", out)
        assert proc.returncode == 2, (kind, proc.stderr[-2000:])
        assert "Traceback" not in proc.stderr, kind
        assert f"output folder {out}" in proc.stderr and phrase in proc.stderr, (kind, proc.stderr)


def test_bad_reproduce_arguments(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    proc = tsto("reproduce", "--out", a_file / "x", "--studies", ROOT / "cases" / "studies",
                "--report", tmp_path / "r" / "report.md")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and f"output folder {a_file / 'x'}" in proc.stderr
    # a missing --studies folder, --procs 0, an empty --hostfile, --only of no study: probes
    # of tests/bad_inputs/


# ------------------------------------------------------------------ interrupts and internal errors
def test_interrupt_without_a_message_says_so(monkeypatch, capsys):
    """Ctrl-C outside a sweep's own handler (e.g. while its plots are drawn) says so."""
    import tsto_mdo.cli as cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_load", interrupted)
    assert cli_main(["vehicle", str(BASELINE)]) == 130
    assert capsys.readouterr().err.strip() == "tsto: interrupted (Ctrl-C)"


def test_internal_error_is_a_sentence_and_a_saved_traceback(monkeypatch, capsys):
    import tsto_mdo.cli as cli

    def bug(args):
        return 1 / 0

    monkeypatch.setattr(cli, "_load", bug)
    monkeypatch.delenv("TSTO_TRACEBACK", raising=False)
    assert cli_main(["run", str(BASELINE)]) == 3
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error (a bug, not your input): ZeroDivisionError" in err
    saved = Path(err.split("the traceback is in ")[1].split(";")[0])
    assert "ZeroDivisionError" in saved.read_text() and "in bug" in saved.read_text()
    saved.unlink()
    monkeypatch.setenv("TSTO_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        cli_main(["run", str(BASELINE)])


# ------------------------------------------------------------------ the output-folder lock
HOLD = """
import sys, time
from tsto_mdo.outdir import acquire
acquire(sys.argv[1], "holder")
print("held", flush=True)
time.sleep(120)
"""


def _holder(folder: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_second_writer_refused_with_the_holders_pid(tmp_path):
    out = tmp_path / "out"
    holder = _holder(out)
    try:
        with pytest.raises(OutDirBusy, match=f"output folder {out} is in use by pid {holder.pid}"):
            outdir.acquire(out)
        proc = tsto("vehicle", BASELINE, "--out", out)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert f"output folder {out} is in use by pid {holder.pid}" in proc.stderr
        assert not (out / "summary.json").exists()
    finally:
        holder.kill()
        holder.wait()


def test_second_doe_on_the_same_folder_refused(tmp_path):
    from tsto_mdo.drivers.doe import run_doe
    out = tmp_path / "doe"
    holder = _holder(out)
    try:
        with pytest.raises(OutDirBusy, match=f"in use by pid {holder.pid}"):
            run_doe(_case(tmp_path, "one", ONE_CASE_DOE), out, progress=False, plots=False)
        assert not (out / "records").exists()
    finally:
        holder.kill()
        holder.wait()


def test_stale_lock_of_a_killed_process_is_taken_over(tmp_path):
    out = tmp_path / "out"
    holder = _holder(out)
    holder.send_signal(signal.SIGKILL)  # no clean-up: the lock file stays, naming a dead pid
    holder.wait()
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == holder.pid
    with output_lock(out, "test") as path:
        assert json.loads((path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert not (out / LOCK_NAME).exists()  # released: removed
    # a lock file naming a pid that does not run (copied folder, crash) is no lock either
    (out / LOCK_NAME).write_text(json.dumps({"pid": 999999, "host": "elsewhere", "command": "tsto run"}))
    proc = tsto("vehicle", BASELINE, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text())["case"] == "baseline"


def test_lock_is_reentrant_within_a_process(tmp_path):
    out = tmp_path / "out"
    with output_lock(out):
        with output_lock(out):  # e.g. a command holding the folder calls run_doe on it
            assert outdir.holds(out)
        assert outdir.holds(out) and (out / LOCK_NAME).exists()
    assert not outdir.holds(out)


def test_two_concurrent_runs_one_refused_the_other_complete(tmp_path):
    """`( tsto run X & tsto run X & wait )`: the second gets exit 2 naming the first;
    the first completes with a readable summary."""
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    first = subprocess.Popen([sys.executable, "-m", "tsto_mdo.cli", "vehicle", str(BASELINE), "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    for _ in range(600):  # until the first holds the folder
        if outdir.read_holder(out).get("pid") == first.pid or first.poll() is not None:
            break
        time.sleep(0.05)
    second = tsto("vehicle", BASELINE, "--out", out)
    _stdout, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert second.returncode == 2 and "Traceback" not in second.stderr
    assert f"is in use by pid {first.pid}" in second.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["first_stage"]["total_mass_kg"] > summary["upper_stage"]["total_mass_kg"] > 0


# ------------------------------------------------------------------ atomic writes
def test_atomic_write_replaces_whole_or_not_at_all(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text("old")
    inode = path.stat().st_ino
    with atomic_write(path) as fh:
        fh.write("new, half")
        assert path.read_text() == "old"  # a reader meanwhile sees the old file whole
        fh.write(" and the rest")
    assert path.read_text() == "new, half and the rest"
    assert path.stat().st_ino != inode  # renamed over, not rewritten in place
    with pytest.raises(RuntimeError), atomic_write(path) as fh:
        fh.write("broken")
        raise RuntimeError("the writer fails half way")
    assert path.read_text() == "new, half and the rest"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temporary left
    atomic_write_text(path, "third")
    assert path.read_text() == "third" and oct(path.stat().st_mode & 0o777) != oct(0o600)


def test_summary_and_csv_writers_are_atomic(tmp_path, monkeypatch):
    from tsto_mdo.reporting import summary as summary_mod
    from tsto_mdo.reporting.summary import write_summary
    path = write_summary({"case": "a", "x": 1.0}, tmp_path)
    inode = path.stat().st_ino
    write_summary({"case": "b", "x": 2.0}, tmp_path)
    assert json.loads(path.read_text()) == {"case": "b", "x": 2.0} and path.stat().st_ino != inode
    # a failure while writing keeps the previous summary
    monkeypatch.setattr(summary_mod, "atomic_write_text", _failing_writer)
    with pytest.raises(OSError):
        write_summary({"case": "c"}, tmp_path)
    assert json.loads(path.read_text())["case"] == "b"


def _failing_writer(path, text):
    with atomic_write(path) as fh:
        fh.write(text[:5])
        raise OSError(28, "No space left on device", str(path))


def test_write_error_mid_run_is_exit_2_with_the_path(tmp_path, monkeypatch, capsys):
    from tsto_mdo.reporting import summary as summary_mod
    monkeypatch.setattr(summary_mod, "atomic_write_text", _failing_writer)
    assert cli_main(["vehicle", str(BASELINE), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and str(tmp_path / "o" / "summary.json") in err


# ------------------------------------------------------------------ stale sweep files
def test_sweep_stops_orphaned_ranks_and_removes_stale_files(tmp_path):
    """What a killed `tsto doe --procs N` leaves (job file, rank registrations, ranks still
    running) is cleaned up by the next sweep of the folder before it reads the records."""
    from tsto_mdo.drivers import doe_worker
    from tsto_mdo.drivers.doe_parallel import stop_orphans
    out = tmp_path / "doe"
    out.mkdir()
    orphan = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        (out / "worker-20260101T000000-1-abc-r0.json").write_text(json.dumps(doe_worker.process_info(orphan.pid)))
        (out / "worker-20260101T000000-1-abc-r1.json").write_text(json.dumps({"pid": 999999, "host": doe_worker.hostname()}))
        (out / "pending-20260101T000000-1-abc.json").write_text("{}")
        (out / "setup-failures-20260101T000000-1-abc-r0.json").write_text("{}")
        with output_lock(out):
            stopped = stop_orphans(out, grace_s=5.0)
        assert stopped == [orphan.pid]
        assert orphan.wait(timeout=10) == -signal.SIGTERM
        left = sorted(p.name for p in out.iterdir())
        assert left == [], left
    finally:
        orphan.kill()
        orphan.wait()


def test_outdir_error_types():
    assert issubclass(OutDirBusy, OutDirError)
    with pytest.raises(CaseError, match="is a folder, not a case file"):
        load_case(ROOT / "cases")


def test_diverging_mass_loop_names_the_growing_mass(tmp_path):
    """A 0.3 m fuselage (allowed) cannot carry 30 t of propellant: the loop runs away (after
    50 iterations it is past 1e8 kg, with a gain per iteration near 1: diverging, or
    creeping towards an absurd fixed point) and the reason names the fuselage row, not only
    the solver's iteration count."""
    from tsto_mdo.drivers.run_case import run_vehicle
    res = run_vehicle(_case(tmp_path, "thin", "[first_stage.fuselage]\ndiameter_m = 0.3\n"), tmp_path / "o")
    assert res.error and "failed to converge" in res.error
    assert ("the mass loop diverges" in res.error or "the mass loop converges slowly: each" in res.error)
    assert "'fuselage' mass" in res.error and "1315 diameters of 0.3 m" in res.error
    assert res.summary["first_stage"]["total_mass_kg"] > 1e7
    added = float(res.error.split("adds ")[1].split("%")[0])
    assert abs(added) > 0.1  # after 50 iterations the loop still moves by > 0.1 % per iteration
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["error"] == res.error
    # a fuselage that closes (0.8 m) reports no error
    assert run_vehicle(_case(tmp_path, "ok", "[first_stage.fuselage]\ndiameter_m = 0.8\n")).error is None


def test_file_system_without_locks_warns_and_runs(tmp_path, monkeypatch, capsys):
    """NFS without lockd: flock fails with ENOLCK; the run goes on, saying it is unguarded."""
    import errno
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with output_lock(tmp_path / "nfs") as path:
        assert path.is_dir()
    assert "has no file locks (No locks available)" in capsys.readouterr().err


def test_optimize_with_a_failing_start_point_says_so_and_writes_the_summary(tmp_path):
    """400 kg of first-stage propellant burn out long before staging: the optimizer cannot
    start. As `tsto run`, exit 1 and a summary.json with the error key."""
    case = tmp_path / "start.toml"
    case.write_text(f'extends = "{(ROOT / "cases" / "optimize_baseline.toml").as_posix()}"\n'
                    '[first_stage]\npropellant_mass_kg = 400.0\n')
    out = tmp_path / "out"
    proc = tsto("optimize", case, "--out", out)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "the start point cannot be analysed" in proc.stderr and "burn-out before" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["error"].startswith("the start point cannot be analysed") and "burn-out" in summary["error"]
    assert summary["first_stage"]["propellant_mass_kg"] == 400.0  # the start point's own summary


# ------------------------------------------------------------------ refused runs leave nothing
def test_folder_made_for_a_refused_run_is_removed(tmp_path):
    """output_lock(discard_on=...): the folders a refused run made go again (with what it
    wrote), a folder that was there stays, and so does a parent another run wrote into."""
    out = tmp_path / "made" / "case"
    with pytest.raises(CaseError), output_lock(out, discard_on=(CaseError,)):
        (out / "cases.sql").write_text("x")
        raise CaseError("refused")
    assert not (tmp_path / "made").exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    with pytest.raises(CaseError), output_lock(kept, discard_on=(CaseError,)):
        raise CaseError("refused")
    assert kept.is_dir()
    shared = tmp_path / "shared"
    with pytest.raises(CaseError), output_lock(shared / "a", discard_on=(CaseError,)):
        (shared / "b").mkdir()  # another run's folder next to ours
        raise CaseError("refused")
    assert sorted(p.name for p in shared.iterdir()) == ["b"]
    with pytest.raises(RuntimeError), output_lock(tmp_path / "failed", discard_on=(CaseError,)):
        (tmp_path / "failed" / "summary.json").write_text("{}")
        raise RuntimeError("an analysis failure keeps its summary")
    assert (tmp_path / "failed" / "summary.json").exists()


def test_hostfile_and_study_names_checked_before_anything_starts(tmp_path):
    from tsto_mdo.drivers.processes import hostfile_problem
    from tsto_mdo.drivers.reproduce import unknown_studies
    hosts = tmp_path / "hosts"
    hosts.write_text("# cluster nodes\n\n   \n")
    assert "names no host" in hostfile_problem(hosts)
    hosts.write_text("# cluster nodes\nnode1 slots=4\n")
    assert hostfile_problem(hosts) is None
    assert hostfile_problem(tmp_path / "none") == f"--hostfile {tmp_path / 'none'}: no such file"
    studies = ROOT / "cases" / "studies"
    assert unknown_studies(studies, ["aspect_ratio"]) is None and unknown_studies(studies, None) is None
    problem = unknown_studies(studies, ["aspect_ratio", "no_such", "also_not"])
    assert problem.startswith("--only also_not no_such: no such study in") and "aspect_ratio, case_studies" in problem


def test_wing_off_the_fuselage_refused_by_vehicle_and_run_alike(tmp_path):
    """The packaged fuselage's length is a model output: the wing is checked once the vehicle
    is sized (before aero and trajectory), the same CaseError for `tsto vehicle` and `tsto run`,
    and an AnalysisError (PlacementError) at a design point an optimizer or sweep chose. The
    Shuttle's theoretical glove root reaches ahead of the nose inside the body (its case file
    says so): its exposed root is on the body, so it runs."""
    import openmdao.api as om

    from tsto_mdo.components.geometry import PlacementError
    from tsto_mdo.drivers.run_case import run_case, run_vehicle
    from tsto_mdo.groups.vehicle import build_vehicle_problem
    case = _case(tmp_path, "far", "[first_stage.fuselage]\nwing_position_to_base_m = 30.0\n")
    for driver in (run_vehicle, run_case):
        with pytest.raises(CaseError, match=r"far\.toml: first_stage\.fuselage\.wing_position_to_base_m = 30 m puts "
                                            r"the wing's exposed root leading edge .* ahead of the nose"):
            driver(case, tmp_path / driver.__name__)
        assert not (tmp_path / driver.__name__ / "cases.sql").exists()
    assert issubclass(PlacementError, om.AnalysisError)
    prob = build_vehicle_problem(load_case(BASELINE))
    prob.set_val("first_stage:fuselage:wing_position_to_base", 30.0)
    with pytest.raises(PlacementError):
        prob.run_model()
    assert run_vehicle(ROOT / "cases" / "validation" / "shuttle_orbiter.toml").error is None


# ----------------------------------------------------------------- interrupted optimisation
INTERRUPTED_CASE = """
[optimize]
library = "scipy"
max_iterations = 30
fd_form = "forward"
[[optimize.design_variables]]
name = "trajectory.staging_flight_path_angle_deg"
lower = 65
upper = 85
# a second variable that moves the objective, so the run takes more than 3 evaluations
# (measured 7 with SciPy SLSQP; the angle alone is feasible after 2 and SLSQP stops)
[[optimize.design_variables]]
name = "upper_stage.propellant_mass_kg"
lower = 4000
upper = 8000
ref = 1000
"""


def _expected_row(rows: list[dict]) -> dict:
    """The design an interrupted run reports (tsto_mdo.drivers.optimize._interrupted_row), from
    the history CSV: the lowest objective among the feasible rows, else the last row evaluated."""
    ok = [r for r in rows if not r["failed"]]
    feasible = [r for r in ok if float(r["worst_violation"]) <= 0.0]
    return min(feasible, key=lambda r: float(r["objective"])) if feasible else ok[-1]


def _interrupted_after_three(command: str, case: Path, out: Path) -> tuple[str, list[dict], dict]:
    """`tsto COMMAND CASE --out OUT` in a subprocess, sent SIGINT once it prints its 3rd
    evaluation (no timings); asserts exit 130 with no traceback and at least 3 rows in the
    history CSV (every evaluation finished before the signal was handled). Returns stderr,
    the history rows and summary.json."""
    import csv
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "tsto_mdo.cli", command, str(case), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        for line in proc.stdout:  # the run prints one line per evaluation as it finishes it
            if line.split()[:2] == ["eval", "3"]:
                proc.send_signal(signal.SIGINT)
                break
        _, stderr = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    with (out / "optimization_history.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) >= 3
    return stderr, rows, json.loads((out / "summary.json").read_text())


def test_sigint_after_the_third_evaluation_writes_the_best_design_so_far(tmp_path):
    """Ctrl-C of `tsto optimize` (SIGINT, sent once the 3rd evaluation is printed): exit 130,
    summary.json of the design so far marked interrupted, the history CSV, the paths printed."""
    case, out = _case(tmp_path, "interrupted", INTERRUPTED_CASE), tmp_path / "out"
    stderr, rows, summary = _interrupted_after_three("optimize", case, out)
    opt, row = summary["optimization"], _expected_row(rows)
    assert opt["status"] == "interrupted" and opt["success"] is False and opt["interrupted_by"].startswith("SIGINT")
    assert opt["evaluations"] == len(rows) and opt["reported_evaluation"] == int(row["evaluation"])
    angle = float(row["trajectory.staging_flight_path_angle_deg"])
    assert opt["design"] == {"trajectory.staging_flight_path_angle_deg": pytest.approx(angle, rel=1e-12),
                             "upper_stage.propellant_mass_kg": pytest.approx(
                                 float(row["upper_stage.propellant_mass_kg"]), rel=1e-12)}
    # the summary is that design's own run: staging is triggered at the design's angle
    assert summary["staging"]["flight_path_angle_deg"] == pytest.approx(angle, abs=1e-6)
    assert summary["feasible"] is (float(row["worst_violation"]) <= 0.0)
    # the files are named on stderr, the SQLite record of every evaluation among them
    for name in ("summary.json", "optimization_history.csv", "optimization.sql"):
        assert str(out / name) in stderr


# Writers that are not the atomic helper, each with why: the package's CSV and JSON files are
# written by tsto_mdo.outdir.atomic_write (README: replaced atomically)
NON_ATOMIC_WRITERS = {
    # JSON lines appended and fsynced one closed point at a time; a line a kill cut short is
    # skipped on reading (the point re-runs), so appending is the atomic unit
    ("tsto_mdo/drivers/doe_close.py", 'open("a")'),
    # IPOPT's C++ stdout sent to a scratch file while an option is checked
    ("tsto_mdo/drivers/optimizers.py", 'open(path, "wb")'),
    # the solver's own input file and log (VSPAERO), not files other programs read
    ("tsto_mdo/aero/vspaero.py", 'open(os.path.join(dest, "vspaero.log"), "w")'),
    ("tsto_mdo/aero/vspaero.py", 'open(path, "w")'),
    # the polar cache: a lock file, and its own temporary file + os.replace
    ("tsto_mdo/aero/polar_cache.py", 'open(folder / "locks" / f"{k}.lock", "a")'),
    ("tsto_mdo/aero/polar_cache.py", 'os.fdopen(fd, "w")'),
    # a Markdown report (not CSV or JSON)
    ("tsto_mdo/reporting/validation_report.py", "report.write_text("),
}
# open(..., "w"/"a"/"x"[b][+] ...) (the mode then "," or ")"), os.fdopen likewise, X.write_text(
_WRITER = re.compile(r"""\b(?:os\.fdopen|open)\((?:[^()]|\([^()]*\))*?["'][wax]b?\+?["']\s*[,)]|\w+\.write_text\(""")


def test_every_csv_and_json_writer_is_atomic():
    """Every file write of the package found by its text (open with a write or append mode,
    write_text) other than the atomic helper itself is listed above with its reason: a new
    writer fails here until it uses tsto_mdo.outdir.atomic_write or is added with one."""
    found = set()
    for path in sorted((ROOT / "tsto_mdo").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel == "tsto_mdo/outdir.py":  # the helper
            continue
        found |= {(rel, m.group(0)) for m in _WRITER.finditer(path.read_text())}
    assert found == NON_ATOMIC_WRITERS


def test_sigterm_during_a_closure_records_it_as_interrupted(tmp_path, monkeypatch, capsys):
    """SIGTERM (sent to this process right after the 2nd evaluation, from the run's own
    per-evaluation hook) ends `tsto close` as Ctrl-C does: exit 130, the summary's closure
    entry "interrupted" with the design so far, the history CSV."""
    from tsto_mdo.drivers import optimize as optimize_mod
    take = optimize_mod._Snapshots.take

    def take_then_terminate(self, prob, history):
        take(self, prob, history)
        if len(history) == 2:
            os.kill(os.getpid(), signal.SIGTERM)  # handled where Python runs next

    monkeypatch.setattr(optimize_mod._Snapshots, "take", take_then_terminate)
    previous = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "out"
    assert cli_main(["close", str(_case(tmp_path, "terminated", INTERRUPTED_CASE)), "--out", str(out)]) == 130
    assert signal.getsignal(signal.SIGTERM) is previous  # the handler is the run's only
    err = capsys.readouterr().err
    assert "interrupted by SIGTERM after 2 evaluations" in err and str(out / "summary.json") in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["closure"]["status"] == "interrupted"
    assert summary["optimization"]["status"] == "interrupted" and summary["optimization"]["evaluations"] == 2
    assert summary["closure"]["propellant_mass_fraction"] == summary["upper_stage"]["propellant_mass_fraction"]
    assert len((out / "optimization_history.csv").read_text().splitlines()) == 3  # header + 2 evaluations


def test_interrupted_before_any_evaluation_says_so(tmp_path):
    """No design evaluated yet: summary.json says so in its error key (as any run that computed
    nothing), marked interrupted; SIGTERM is named as such."""
    from tsto_mdo.drivers import optimize as optimize_mod
    from tsto_mdo.drivers.optimizers import resolve_optimizer
    config = load_case(_case(tmp_path, "early", INTERRUPTED_CASE))
    choice = resolve_optimizer(config.optimize)
    exc = optimize_mod.interrupted(optimize_mod._Terminated("SIGTERM"), tmp_path, config, choice.algorithm.library,
                                   choice.algorithm.name, [], {}, 0.5)
    assert isinstance(exc, KeyboardInterrupt) and exc.paths["summary"] == tmp_path / "summary.json"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["error"] == "interrupted by SIGTERM before any design was evaluated"
    assert summary["optimization"]["status"] == "interrupted" and summary["optimization"]["design"] is None
    assert "recorder" not in exc.paths  # no SQLite record was written here


def test_sigint_during_a_reduced_space_closure_writes_the_design_so_far(tmp_path):
    """Ctrl-C of `tsto close` on the baseline (the reduced-space scheme: self-steering upper
    stage, the standard variables), sent once its 3rd model run is printed: exit 130, the
    summary of the best feasible design so far (else the last run) with both statuses
    "interrupted", the history CSV, the paths printed."""
    out = tmp_path / "out"
    stderr, rows, summary = _interrupted_after_three("close", BASELINE, out)
    opt, row = summary["optimization"], _expected_row(rows)
    assert opt["status"] == "interrupted" and summary["closure"]["status"] == "interrupted"
    assert opt["algorithm"] == "reduced-space Newton + Brent" and opt["reported_evaluation"] == int(row["evaluation"])
    assert summary["staging"]["flight_path_angle_deg"] == pytest.approx(
        float(row["trajectory.staging_flight_path_angle_deg"]), abs=1e-6)
    for name in ("summary.json", "optimization_history.csv"):
        assert str(out / name) in stderr
