"""Sweep points that fail for the machine, not the design: refused before the first point
(an optimizer that is not installed, as `tsto optimize` refuses it) or recorded as such and
run again by the next sweep (tsto_mdo.drivers.doe_failures)."""
from __future__ import annotations

import csv
import sys
import traceback
from pathlib import Path

import openmdao.api as om
import pytest

from tsto_mdo.cli import main as cli_main
from tsto_mdo.drivers.doe import run_doe
from tsto_mdo.drivers.doe_failures import PREFIX, environment_failure_in, is_environment_error

ROOT = Path(__file__).resolve().parents[1]
BASELINE = (ROOT / "cases" / "baseline.toml").as_posix()


def _closed(tmp_path: Path, driver: str = "scipy") -> Path:
    """Two points, each closed over the staging angle."""
    path = tmp_path / "closed_two.toml"
    path.write_text(f'''extends = "{BASELINE}"
[case]
name = "closed_two"
[optimize]
library = "{driver}"
max_iterations = 3
fd_form = "forward"
[[optimize.design_variables]]
name = "trajectory.staging_flight_path_angle_deg"
lower = 70
upper = 86
[doe]
generator = "list"
each_case = "close"
[[doe.factors]]
name = "first_stage.wing.panels[0].span_m"
[[doe.cases]]
values = [11.0]
[[doe.cases]]
values = [12.0]
''')
    return path


def _first_line(err: str) -> str:
    return next(ln for ln in err.splitlines() if ln.strip())


@pytest.mark.parametrize("driver, module", [("ipopt", "cyipopt"), ("pyoptsparse", "pyoptsparse")])
def test_closed_sweep_with_an_optimizer_not_installed_is_refused_like_optimize(tmp_path, monkeypatch, capsys,
                                                                               driver, module):
    """The review's case: every point recorded "failed", exit 0, and the failures counted as
    done. Now exit 2 before the first point, with the very sentence of `tsto optimize`
    (sys.modules[name] = None makes `import name` raise ImportError: not installed)."""
    monkeypatch.setitem(sys.modules, module, None)
    case, out = _closed(tmp_path, driver), tmp_path / "out"
    assert cli_main(["optimize", str(case), "--out", str(tmp_path / "opt")]) == 2
    refused = _first_line(capsys.readouterr().err)
    assert "not installed" in refused
    assert cli_main(["doe", str(case), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert _first_line(err) == refused and "Traceback" not in err
    assert not out.exists()  # refused before anything was written, no point recorded


def test_the_optimizer_missing_on_a_rank_is_an_environment_failure(tmp_path, monkeypatch):
    """The launcher checked the optimizer; a rank (another machine) without it records the
    point as an environment failure, not as a failure of the design."""
    from tsto_mdo.case import load_case
    from tsto_mdo.drivers.doe_close import closed_point_record
    from tsto_mdo.drivers.doe_plan import make_plan, resolve_case
    config = load_case(_closed(tmp_path, "ipopt"))
    resolved = resolve_case(config, make_plan(config)[0])
    monkeypatch.setitem(sys.modules, "cyipopt", None)
    rec = closed_point_record("id", resolved, ("upper_stage.propellant_mass_fraction",))
    assert rec["environment"] is True and rec["success"] is False
    assert rec["message"].startswith(PREFIX) and "not installed" in rec["message"]


def _raising(exc: BaseException):
    def close(*args, **kwargs):
        raise exc
    return close


def test_environment_failures_of_closed_points_run_again(tmp_path, monkeypatch):
    """Run 1: the closure cannot import a package (ModuleNotFoundError): both points recorded
    as environment failures, shown failed. Run 2 (the package back; the design itself now
    fails its analysis): both run again and are recorded as failures of the design. Run 3:
    nothing left to run, the design's failures are results."""
    case, out = _closed(tmp_path), tmp_path / "out"
    monkeypatch.setattr("tsto_mdo.drivers.close.close", _raising(ModuleNotFoundError("No module named 'dymos'")))
    first = run_doe(case, out, progress=False, plots=False)
    assert first.ran == 2 and first.n_failed == 2
    assert all(r.environment and r.message.startswith(PREFIX + "ModuleNotFoundError") for r in first.records.values())
    with first.csv_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["closure.status"] for r in rows] == ["failed (environment)"] * 2
    monkeypatch.setattr("tsto_mdo.drivers.close.close", _raising(om.AnalysisError("the turn cannot be flown")))
    second = run_doe(case, out, progress=False, plots=False)
    assert second.ran == 2  # retried, without --fresh
    assert all(not r.environment and r.message == "AnalysisError: the turn cannot be flown"
               for r in second.records.values())
    assert run_doe(case, out, progress=False, plots=False).ran == 0


def test_environment_failure_of_an_evaluated_case_runs_again(tmp_path, monkeypatch):
    """An evaluated case whose first-stage flight hits a full disk (OSError) is recorded with its
    traceback; the next run computes it, and its outputs replace the failure. (An
    OSError(errno, text) leaves a component's compute as a TypeError of OpenMDAO 3.45's
    System._call_user_function, which prepends the component's name to args[0], an int:
    doe_failures.unmasked gives the OSError back.)"""
    path = tmp_path / "one.toml"
    path.write_text(f'extends = "{BASELINE}"\n[case]\nname = "one"\n[doe]\ngenerator = "list"\n'
                    '[[doe.factors]]\nname = "trajectory.staging_flight_path_angle_deg"\n'
                    '[[doe.cases]]\nvalues = [79.0]\n')
    out = tmp_path / "out"
    with monkeypatch.context() as m:
        m.setattr("tsto_mdo.components.first_stage_trajectory.simulate_first_stage",
                  _raising(OSError(28, "No space left on device")))
        first = run_doe(path, out, progress=False, plots=False)
    (rec,) = first.records.values()
    assert rec.environment and not rec.success
    assert rec.message == PREFIX + "OSError: [Errno 28] No space left on device"
    second = run_doe(path, out, progress=False, plots=False)
    (rec,) = second.records.values()
    assert second.ran == 1 and rec.success and not rec.environment
    # the baseline's own flight (tests/test_cli.py: the baseline stages at its 79 deg)
    assert rec.outputs["staging.flight_path_angle_deg"] == pytest.approx(79.0, abs=1e-6)
    assert run_doe(path, out, progress=False, plots=False).ran == 0


def _traceback_of(exc: BaseException) -> str:
    try:
        raise exc
    except BaseException:
        return traceback.format_exc()


@pytest.mark.parametrize("exc, environment", [
    (ModuleNotFoundError("No module named 'cyipopt'"), True), (ImportError("cannot import name 'x'"), True),
    (FileNotFoundError(2, "No such file or directory"), True), (MemoryError(), True),
    (PermissionError(13, "Permission denied"), True),
    (om.AnalysisError("first-stage trajectory: stalls"), False), (ValueError("bad value"), False),
    (RuntimeError("solver diverged"), False)])
def test_which_failures_are_the_machines(exc, environment):
    """The exception's type decides, for the live exception and for its recorded traceback alike
    (the last exception line: a design failure raised while handling an ImportError is the design's)."""
    assert is_environment_error(exc) is environment
    assert environment_failure_in(_traceback_of(exc)) is environment
    try:
        try:
            raise ImportError("optional plotting package")
        except ImportError:
            raise exc
    except BaseException:
        assert environment_failure_in(traceback.format_exc()) is environment


def test_a_case_file_factor_with_another_optimizer_is_checked_too(tmp_path, monkeypatch):
    """A ``case_file`` factor brings its file's own [optimize] table: each distinct table is
    checked before the first point (the sweep's own here is SciPy's, installed)."""
    from tsto_mdo.case import CaseError
    other = tmp_path / "ipopt_case.toml"
    other.write_text(_closed(tmp_path, "ipopt").read_text().split("[doe]")[0])
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(_closed(tmp_path).read_text().split("[doe]")[0] + '[doe]\ngenerator = "full_factorial"\n'
                     'each_case = "close"\n[[doe.factors]]\nname = "case_file"\nvalues = ["ipopt_case.toml"]\n')
    monkeypatch.setitem(sys.modules, "cyipopt", None)
    with pytest.raises(CaseError, match="not installed"):
        run_doe(sweep, tmp_path / "out", progress=False, plots=False)
    assert not (tmp_path / "out").exists()


def test_an_oserror_openmdao_masks_is_given_back():
    """OpenMDAO's component wrapper (System._call_user_function) on an OSError(errno, text)
    raised in compute: the TypeError it raises instead carries the OSError as its context."""
    from tsto_mdo.drivers.doe_failures import unmasked

    class Disk(om.ExplicitComponent):
        def setup(self):
            self.add_input("x", 1.0)
            self.add_output("y", 1.0)

        def compute(self, inputs, outputs):
            raise OSError(28, "No space left on device")

    prob = om.Problem(reports=False)
    prob.model.add_subsystem("disk", Disk())
    prob.setup()
    with pytest.raises(TypeError) as info:  # if OpenMDAO fixes this, unmasked is moot
        prob.run_model()
    original = unmasked(info.value)
    assert isinstance(original, OSError) and original.errno == 28 and is_environment_error(original)
    plain = TypeError("a bug")
    assert unmasked(plain) is plain
