"""The driver and recorder that run and record the cases of a DOE sweep (:mod:`tsto_mdo.drivers.doe`).

Built on OpenMDAO's public API and the extension points of its templates
(``openmdao scaffold --base=Driver`` / ``--base=CaseRecorder``), not on ``om.DOEDriver``:
OpenMDAO 3.45's DOEDriver records every case with ``success = 1``, a failed one included
(docs/architecture.md, "OpenMDAO's DOE success flag"), and what it keeps of a case's
outcome is private. So :class:`SweepDriver` runs the list of cases itself, one driver
record per case as DOEDriver writes it (same case names ``DOEDriver_List|k``, same
variables), and :class:`OutcomeRecorder`, an ``om.SqliteRecorder``, writes the case's own
success flag and traceback into that record.

Per case: the model's outputs go back to their state right after set-up (the nonlinear
solvers start from the current outputs, so a case's result does not depend on which cases
ran before it on this process), the case's values are set (``Problem.set_val``) and the
model runs once. A failure of the analysis (any ``Exception``) is a result: recorded with
success 0 and the traceback. An interrupt (Ctrl-C, SIGTERM) records nothing for that case,
so it runs again on resume.
"""
from __future__ import annotations

import traceback
import weakref

import openmdao.api as om
from openmdao.core.driver import Driver, DriverResult, RecordingDebugging

from .doe_failures import unmasked

CASE_NAME = "DOEDriver_List"  # the records' case names, as OpenMDAO's DOEDriver names them


class OutcomeRecorder(om.SqliteRecorder):
    """SqliteRecorder that records a driver case with the driver's ``case_outcome``
    ((success, message) of the case just run), where OpenMDAO puts success 1 and no message."""

    def record_iteration_driver(self, driver, data, metadata):
        outcome = getattr(driver, "case_outcome", None)
        if outcome is not None:
            metadata = {**metadata, "success": int(outcome[0]), "msg": outcome[1]}
        super().record_iteration_driver(driver, data, metadata)


def _failure_text(exc: BaseException) -> str:
    """The recorded traceback of a failed case: the environment error OpenMDAO masked
    (:func:`~tsto_mdo.drivers.doe_failures.unmasked`) in place of the mask, else the error's."""
    original = unmasked(exc)
    if original is exc:
        return traceback.format_exc()
    return "".join(traceback.format_exception(type(original), original, original.__traceback__))


class SweepDriver(Driver):
    """Runs ``cases`` (each a list of (variable, value, units)) once each, from the model's
    state after set-up, one driver record per case; ``on_case(success)`` after each."""

    def __init__(self, cases, on_case=None, **kwargs):
        super().__init__(**kwargs)
        self.supports["integer_design_vars"] = True
        self.supports["optimization"] = False
        self.cases = list(cases)
        self.on_case = on_case
        self.case_outcome: tuple[bool, str] | None = None  # (success, message) of the current case
        self._prob = None

    def _setup_driver(self, problem):
        super()._setup_driver(problem)
        self._prob = weakref.ref(problem)

    def _get_name(self):
        return CASE_NAME

    def record_iteration(self):
        if self.case_outcome is None:  # interrupted: the case is not done
            return
        super().record_iteration()

    @DriverResult.track_stats(kind="model")
    def _run_case_model(self, model) -> tuple[bool, str]:
        try:
            model.run_solve_nonlinear()
        except Exception as exc:  # the design's failure, or the machine's (doe_failures)
            text = _failure_text(exc)
            if not isinstance(exc, om.AnalysisError):
                print(text)  # as OpenMDAO's DOEDriver shows an unexpected error
            return False, text
        return True, ""

    def run(self):
        prob = self._prob()
        outputs = prob.model.get_nonlinear_vectors()[1]
        start = outputs.asarray(copy=True)
        self.result.reset()
        self.iter_count = 0
        for case in self.cases:
            outputs.set_val(start)
            for name, value, units in case:
                prob.set_val(name, value, units=units)
            self.case_outcome = None
            with RecordingDebugging(self._get_name(), self.iter_count, self):
                self.case_outcome = self._run_case_model(prob.model)
            self.iter_count += 1
            if self.on_case is not None:
                self.on_case(self.case_outcome[0])
        return False
