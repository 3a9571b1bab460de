"""The driver and recorder of a DOE sweep's cases (tsto_mdo/drivers/doe_driver.py), on a model of
two components whose answers are known exactly, and the OpenMDAO defect they work around
(docs/architecture.md, "OpenMDAO's DOE success flag")."""
from __future__ import annotations

import numpy as np
import openmdao.api as om
import pytest

from tsto_mdo.drivers.doe_driver import CASE_NAME, OutcomeRecorder, SweepDriver
from tsto_mdo.drivers.doe_failures import environment_failure_in

START = 7.0  # the state the implicit component's output is set up with


class _Doubler(om.ExplicitComponent):
    """y = 2 x [m]; AnalysisError for x > 1 km, a full disk (OSError) for x = 5 km, Ctrl-C for x = 9 km."""

    def setup(self):
        self.add_input("x", 0.0, units="m")
        self.add_output("y", 0.0, units="m")

    def compute(self, inputs, outputs):
        x = inputs["x"][0]
        if x == 9000.0:
            raise KeyboardInterrupt
        if x == 5000.0:
            raise OSError(28, "No space left on device")
        if x > 1000.0:
            raise om.AnalysisError("x past 1 km")
        outputs["y"] = 2.0 * x


class _Remembers(om.ImplicitComponent):
    """Solves z = y and keeps in ``z_start`` the value z had when the solve began."""

    def setup(self):
        self.add_input("y", 0.0, units="m")
        self.add_output("z", START, units="m")
        self.add_output("z_start", 0.0, units="m")

    def solve_nonlinear(self, inputs, outputs):
        outputs["z_start"] = outputs["z"]
        outputs["z"] = inputs["y"]


def _sweep(tmp_path, xs_km, on_case=None):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("double", _Doubler(), promotes=["*"])
    prob.model.add_subsystem("remember", _Remembers(), promotes=["*"])
    prob.model.add_design_var("x", units="km")
    prob.driver = SweepDriver([[("x", x, "km")] for x in xs_km], on_case=on_case)
    prob.driver.recording_options["includes"] = ["*"]
    path = tmp_path / "cases.sql"
    prob.driver.add_recorder(OutcomeRecorder(str(path), record_viewer_data=False))
    prob.setup(check=False)
    try:
        prob.run_driver()
    finally:
        prob.cleanup()
    reader = om.CaseReader(str(path))
    return [reader.get_case(n) for n in reader.list_cases("driver", recurse=False, out_stream=None)]


def test_a_failed_case_is_recorded_as_failed_with_its_reason(tmp_path):
    seen = []
    cases = _sweep(tmp_path, [0.5, 2.0, 0.25], on_case=seen.append)
    assert [c.name for c in cases] == [f"rank0:{CASE_NAME}|{k}" for k in range(3)]
    assert [c.success for c in cases] == [1, 0, 1] and seen == [True, False, True]
    assert cases[1].msg.strip().splitlines()[-1] == (  # OpenMDAO names the component that raised
        "openmdao.core.analysis_error.AnalysisError: 'double' <class _Doubler>: Error calling compute(), x past 1 km")
    assert cases[0].msg == cases[2].msg == ""
    # the values are the case's own: y = 2 x, in the model's units (the case set x in km)
    assert cases[0].get_val("y", units="m")[0] == pytest.approx(1000.0)
    assert cases[2].get_val("y", units="m")[0] == pytest.approx(500.0)
    assert cases[2].get_val("x", units="km")[0] == pytest.approx(0.25)


def test_every_case_starts_from_the_state_after_set_up(tmp_path):
    """The solve of case k starts from z = START, not from case k-1's answer (a failed case's
    partial state included), so a case's result does not depend on the cases before it."""
    cases = _sweep(tmp_path, [0.5, 2.0, 0.25])
    assert [c.get_val("z_start")[0] for c in (cases[0], cases[2])] == [START, START]
    assert cases[2].get_val("z")[0] == pytest.approx(500.0)


def test_a_masked_environment_error_is_recorded_as_itself(tmp_path):
    """OpenMDAO turns an OSError(errno, text) out of compute into a TypeError (doe_failures.unmasked);
    the record names the OSError, so the next sweep runs the case again."""
    cases = _sweep(tmp_path, [5.0, 0.5])
    assert [c.success for c in cases] == [0, 1]
    last = cases[0].msg.strip().splitlines()[-1]
    assert last == "OSError: [Errno 28] No space left on device"
    assert environment_failure_in(cases[0].msg)


def test_an_interrupted_case_is_not_recorded(tmp_path):
    seen = []
    with pytest.raises(KeyboardInterrupt):
        _sweep(tmp_path, [0.5, 9.0, 0.25], on_case=seen.append)
    reader = om.CaseReader(str(tmp_path / "cases.sql"))
    names = reader.list_cases("driver", recurse=False, out_stream=None)
    assert names == [f"rank0:{CASE_NAME}|0"] and seen == [True]


def test_openmdaos_doe_driver_still_records_a_failed_case_as_a_success(tmp_path):
    """The defect SweepDriver works around. When this fails, OpenMDAO records DOEDriver's
    success flag again and the sweep may go back to om.DOEDriver (docs/architecture.md)."""
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("double", _Doubler(), promotes=["*"])
    prob.model.add_design_var("x", units="km")
    prob.driver = om.DOEDriver(om.ListGenerator([[("x", np.array([0.5]))], [("x", np.array([2.0]))]]))
    prob.driver.add_recorder(om.SqliteRecorder(str(tmp_path / "doe.sql"), record_viewer_data=False))
    prob.setup(check=False)
    prob.run_driver()
    prob.cleanup()
    reader = om.CaseReader(str(tmp_path / "doe.sql"))
    cases = [reader.get_case(n) for n in reader.list_cases("driver", recurse=False, out_stream=None)]
    assert [c.success for c in cases] == [1, 1] and cases[1].msg == ""
