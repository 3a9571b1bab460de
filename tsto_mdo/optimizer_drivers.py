"""OpenMDAO drivers of `tsto optimize`, one bookkeeping for all of them.

A base module of the package (it imports nothing of tsto_mdo), so that the trajectories'
optimal-control reference (trajectory/upper_stage_dymos.py) uses the IPOPT driver without
importing the drivers package above it.

- :class:`BackoffScipyOptimizeDriver`: SciPy (SLSQP, COBYLA) through ``om.ScipyOptimizeDriver``;
- :class:`IpoptDriver`: IPOPT through ``cyipopt`` directly (no pyOptSparse);
- :class:`BookkeepingPyOptSparseDriver`: any pyOptSparse optimizer.

Every driver calls ``on_evaluation(failed=None | message)`` after each model evaluation the
optimizer asks for (not the finite-difference runs inside a gradient), keeps the failures in
``failures`` and counts ``gradient_evaluations``.

A failed evaluation (``om.AnalysisError``) is an infeasible point, never a good one in
disguise: IPOPT is told so (``CyIpoptEvaluationError``: it cuts the step back); pyOptSparse
gets its fail flag; SciPy SLSQP, which has no such flag, gets a penalised objective
(last good + 1 + |last good|) and every constraint violated by one ``ref`` (its line search
then backs off). A failed *gradient* stops the run: the optimizer has accepted the point and
cannot step without a derivative. It is taken again by differences in the scaled design
variables, one-sided where a side cannot be analysed (a point next to a region the model
cannot analyse: the baseline's coast-below-80-km cliff); if even that fails,
:class:`OptimizationAborted` ends the run with the reason, and the best feasible design
evaluated so far is kept by the caller. A gradient is never reused from another point.

The model's finite differences step each design variable relatively (``rel_avg``: fd_step x
|x|). For a variable at or next to zero that step collapses to OpenMDAO's minimum, 1e-12, and
the "derivative" is integrator noise over 1e-12 (measured on the free-ascent closure at the
thesis ascent, pull-up delay and extra alpha both 0: d downrange/d delay = -7.6e8 m/s and
d downrange/d extra alpha = -6.4e7 m/deg, against -2.0e3 m/deg by a 0.02 deg step; SLSQP then
stopped with "inequality constraints incompatible"). At such a point (a variable within
``NEAR_ZERO`` of its range from 0) the whole gradient is taken by the differences in the scaled
design variables instead (central, step ``fallback_step`` of the bounds), when the driver is
told that the model steps relatively (``relative_fd_step``, set by tsto optimize).

OpenMDAO has no public API for writing drivers. The private members used here are listed
in :data:`OPENMDAO_INTERNALS` and checked by tests/test_optimize_internals.py, and
pyproject.toml pins the OpenMDAO versions they were tested with.
"""
from __future__ import annotations

import signal

import numpy as np
import openmdao.api as om
from openmdao.core.driver import Driver, RecordingDebugging

# (class, member): what each is used for. Changed in a new OpenMDAO -> the test fails.
OPENMDAO_INTERNALS = (
    (Driver, "_run_solve_nonlinear"),  # the one place every driver runs the model
    (Driver, "_compute_totals"),  # the one place every driver asks for derivatives
    (Driver, "_set_design_vars"),  # x (driver-scaled) -> model, with _vectors["design_var"]
    (Driver, "_get_name"),
    (Driver, "_problem"),
    (om.ScipyOptimizeDriver, "_scipy_optimize_result"),  # SciPy's OptimizeResult (nit, message)
    (om.ScipyOptimizeDriver, "_objfunc"),  # SciPy's callbacks, wrapped
    (om.ScipyOptimizeDriver, "_confunc"),
    (om.ScipyOptimizeDriver, "_gradfunc"),
    (om.ScipyOptimizeDriver, "_congradfunc"),
    (om.pyOptSparseDriver, "_objfunc"),  # pyOptSparse's callbacks, wrapped
    (om.pyOptSparseDriver, "_gradfunc"),
)
# attributes set in setup: design variables, constraints, objectives, the scaled bounds
OPENMDAO_SETUP_ATTRIBUTES = ("_designvars", "_cons", "_objs", "_autoscaler", "_vectors")

INF = 1e20  # IPOPT's "no bound" (its nlp_{lower,upper}_bound_inf default +-1e19)
# a design variable closer to 0 than this fraction of its scaled range has no usable relative
# finite-difference step (see the module docstring)
NEAR_ZERO = 1e-3


class OptimizationAborted(BaseException):
    """The optimizer cannot go on (a gradient failed at a point it accepted).

    A BaseException, so that the catch-all ``except Exception`` of OpenMDAO's and
    pyOptSparse's callback wrappers pass it through to :func:`optimize` unchanged."""


class _Bookkeeping:
    """Evaluation callback, failure log and gradient count shared by the drivers."""

    abort_on_failed_gradient = True

    def _init_bookkeeping(self):
        self.on_evaluation = None  # callback(failed=None | message)
        self.failures: list[str] = []  # every failed evaluation's message
        self.gradient_evaluations = 0
        self.one_sided_gradients = 0  # gradients taken by _one_sided_totals
        self.near_zero_gradients = 0  # gradients taken so because a variable sits at 0 (NEAR_ZERO)
        self.relative_fd_step = False  # the model's finite differences step relatively (rel_avg)
        self.fallback_step = 1e-3  # its step in the driver-scaled design variables
        self.fallback_runs = 0  # model runs of _one_sided_totals
        self._gradient_point = None  # driver-scaled x of the gradient being computed
        self.aborted: str | None = None  # why the run was stopped, if it was
        self._point_failure: str | None = None
        self._swallow_failures = False  # inside a SciPy objective call: record, don't raise

    def _run_solve_nonlinear(self):
        try:
            return super()._run_solve_nonlinear()
        except om.AnalysisError as exc:
            self._point_failure = str(exc)
            if not self._swallow_failures:
                raise

    def _near_zero(self) -> bool:
        """Whether a design variable sits within NEAR_ZERO of its scaled range from 0."""
        values = self.get_design_var_values(driver_scaling=False)
        for name, meta in self._designvars.items():
            scaler = meta.get("total_scaler")
            scaler = 1.0 if scaler is None else np.abs(scaler)
            if np.any(np.mean(np.abs(values[name])) * scaler < NEAR_ZERO):
                return True
        return False

    def _compute_totals(self, of=None, wrt=None, return_format="flat_dict", driver_scaling=True):
        x0 = self._gradient_point
        ours = (x0 is not None and return_format in ("array", "dict") and driver_scaling
                and of is not None and list(wrt) == list(self._designvars))
        if ours and self.relative_fd_step and self._near_zero():  # no usable relative step: differences in the scaled variables
            try:
                jac = self._one_sided_totals(list(of), x0, retake=False)
                return jac if return_format == "array" else self._as_dict(jac, list(of))
            except om.AnalysisError as exc:
                self.failures.append(f"gradient: {exc}")
                error = exc
        else:
            try:
                return super()._compute_totals(of=of, wrt=wrt, return_format=return_format,
                                               driver_scaling=driver_scaling)
            except om.AnalysisError as exc:
                self.failures.append(f"gradient: {exc}")
                error = exc
            if ours:
                try:
                    jac = self._one_sided_totals(list(of), x0)
                    return jac if return_format == "array" else self._as_dict(jac, list(of))
                except om.AnalysisError as exc:
                    error = exc
        if self.abort_on_failed_gradient:
            self.aborted = f"a finite-difference step of the gradient failed ({error})"
            raise OptimizationAborted(self.aborted) from error
        raise error

    def _as_dict(self, jac, of):
        """A dense Jacobian as OpenMDAO's {of: {wrt: block}} ("dict" format, pyOptSparse's)."""
        vals = {**self.get_objective_values(), **self.get_constraint_values()}
        rows = np.cumsum([0] + [np.atleast_1d(vals[n]).size for n in of])
        cols = np.cumsum([0] + [self._designvars[n]["size"] for n in self._designvars])
        return {o: {w: jac[rows[i]:rows[i + 1], cols[j]:cols[j + 1]] for j, w in enumerate(self._designvars)}
                for i, o in enumerate(of)}

    def _run_at(self, x):
        self._vectors["design_var"].set_data(x, driver_scaling=True)
        self._set_design_vars(driver_scaling=True)
        self.fallback_runs += 1
        super()._run_solve_nonlinear()  # raises AnalysisError (not the hook: nothing to record)

    def _values(self, names):
        vals = {**self.get_objective_values(), **self.get_constraint_values()}
        return np.concatenate([np.atleast_1d(vals[n]) for n in names])

    def _one_sided_totals(self, of, x0, retake=True):
        """The Jacobian (driver-scaled, rows ``of``) by differences in the driver-scaled design
        variables, step ``fallback_step``: central where both sides can be analysed, one-sided
        where only one can (a point next to a region the model cannot analyse), AnalysisError
        where neither can. Used when the model's own finite differences step into such a region
        (``retake``), or instead of them at a variable next to zero (not ``retake``: its side
        runs then stand for the model's central differences in optimize()'s count)."""
        x0 = np.asarray(x0, dtype=float)  # (the failed finite differences may have left the model elsewhere)
        h = self.fallback_step
        self._run_at(x0)
        f0 = self._values(of)
        jac = np.empty((f0.size, x0.size))
        try:
            for j in range(x0.size):
                side = {}
                for sign in (1.0, -1.0):
                    x = x0.copy()
                    x[j] += sign * h
                    try:
                        self._run_at(x)
                        side[sign] = self._values(of)
                    except om.AnalysisError:
                        pass
                if len(side) == 2:
                    jac[:, j] = (side[1.0] - side[-1.0]) / (2.0 * h)
                elif side:
                    sign, f = next(iter(side.items()))
                    jac[:, j] = (f - f0) / (sign * h)
                else:
                    raise om.AnalysisError(f"design variable entry {j}: the model fails on both sides "
                                           f"of the point at a step of {h:g} (scaled)")
        finally:
            self._run_at(x0)  # leave the model at the point
        if retake:
            self.one_sided_gradients += 1
        else:
            self.near_zero_gradients += 1
            self.fallback_runs -= 2 * x0.size
        return jac

    def _report(self, failed: str | None) -> None:
        if failed is not None:
            self.failures.append(failed)
        if self.on_evaluation is not None:
            self.on_evaluation(failed=failed)


class BackoffScipyOptimizeDriver(_Bookkeeping, om.ScipyOptimizeDriver):
    """ScipyOptimizeDriver for which an AnalysisError marks the point failed, not the run.

    A failure at the start point, or a gradient failure, ends the run (see the module)."""

    FAILED_CONSTRAINT = -1.0  # SciPy's g(x) >= 0 convention, in ref units: violated

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_bookkeeping()
        self._last_good_f: float | None = None
        self._x_eval = self._x_grad = None
        self._failed = False

    def _objfunc(self, x_new):
        self._point_failure = None
        self._swallow_failures = True
        try:
            f = super()._objfunc(x_new)
        finally:
            self._swallow_failures = False
        self._x_eval = np.array(x_new, copy=True)
        msg = self._point_failure
        self._failed = msg is not None
        if self._failed:
            if self._last_good_f is None:
                self._report(msg)
                raise om.AnalysisError(f"the starting design cannot be analysed: {msg}")
            f = self._last_good_f + 1.0 + abs(self._last_good_f)
        else:
            self._last_good_f = float(np.asarray(f).ravel()[0])
        self._report(msg)
        return f

    @property
    def message(self) -> str:
        res = getattr(self, "_scipy_optimize_result", None)
        return str(getattr(res, "message", "")) if res is not None else ""

    @property
    def iterations(self) -> int | None:
        res = getattr(self, "_scipy_optimize_result", None)  # None when the run was stopped
        return int(res.nit) if res is not None and hasattr(res, "nit") else None

    def _at(self, x):
        """Evaluate at x unless it was the last point (SciPy asks for f first; don't rely on it)."""
        if self._x_eval is None or not np.array_equal(x, self._x_eval):
            self._objfunc(x)

    def _confunc(self, x_new, name, dbl, idx):
        self._at(x_new)
        if self._failed:
            return self.FAILED_CONSTRAINT
        return super()._confunc(x_new, name, dbl, idx)

    def _gradfunc(self, x_new):
        self._at(x_new)
        if self._failed:  # SLSQP differentiates at accepted points only
            self.aborted = "the optimizer asked for the gradient at a point that failed"
            raise OptimizationAborted(self.aborted)
        self.gradient_evaluations += 1
        self._gradient_point = np.array(x_new, dtype=float)
        grad = super()._gradfunc(x_new)
        self._x_grad = np.array(x_new, copy=True)
        return grad

    def _congradfunc(self, x_new, name, dbl, idx):
        if self._x_grad is None or not np.array_equal(x_new, self._x_grad):
            self._gradfunc(x_new)  # the cached Jacobian belongs to another point
        return super()._congradfunc(x_new, name, dbl, idx)


class BookkeepingPyOptSparseDriver(_Bookkeeping, om.pyOptSparseDriver):
    """pyOptSparseDriver with the evaluation callback; failed points use pyOptSparse's fail flag."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_bookkeeping()

    def run(self):
        handler = signal.getsignal(signal.SIGINT)  # restored even when the run is aborted
        try:
            return super().run()
        finally:
            signal.signal(signal.SIGINT, handler)

    @property
    def message(self) -> str:
        inform = getattr(getattr(self, "pyopt_solution", None), "optInform", None)
        return str(getattr(inform, "message", "")) if inform is not None else ""

    def _objfunc(self, dv_dict):
        self._point_failure = None
        func_dict, fail = super()._objfunc(dv_dict)
        self._report(self._point_failure if fail else None)
        return func_dict, fail

    def _gradfunc(self, dv_dict, func_dict):
        self.gradient_evaluations += 1
        self._gradient_point = np.concatenate([np.atleast_1d(dv_dict[n]) for n in self._designvars]).astype(float)
        return super()._gradfunc(dv_dict, func_dict)


class IpoptDriver(_Bookkeeping, Driver):
    """IPOPT (cyipopt) over the problem's design variables, objective and constraints.

    ``opt_settings``: IPOPT options by IPOPT's names. Defaults as OpenMDAO's
    pyOptSparseDriver gives IPOPT (limited-memory Hessian, OpenMDAO's ref scaling only,
    MUMPS), so that the two IPOPT paths run the same algorithm. ``iterations``: IPOPT's own
    count (its intermediate callback); ``status``/``message``: its exit status."""

    DEFAULTS = {"hessian_approximation": "limited-memory", "nlp_scaling_method": "user-scaling",
                "linear_solver": "mumps", "print_level": 0, "file_print_level": 5, "print_user_options": "yes",
                "sb": "yes"}  # sb: no banner

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_bookkeeping()
        self.opt_settings: dict = {}
        for key in ("optimization", "inequality_constraints", "equality_constraints", "two_sided_constraints",
                    "gradients"):
            self.supports._read_only = False
            self.supports[key] = True
        self.supports["integer_design_vars"] = False
        self.supports._read_only = True
        self.iterations = 0
        self.status: int | None = None
        self.message = ""
        self._x_eval = self._x_jac = None
        self._f = self._c = self._jac = None
        self._failed = False

    def _get_name(self):
        return "IPOPT"

    def run(self):
        import cyipopt

        self.iter_count = 0
        self.iterations = 0
        with RecordingDebugging(self._get_name(), self.iter_count, self):
            self._run_solve_nonlinear()  # a failing start point raises here, before IPOPT
            self.iter_count += 1
        self._dvs = list(self._designvars)
        self._con_names = list(self._cons)
        self._obj = next(iter(self._objs))
        x0 = np.concatenate([np.atleast_1d(v) for v in self.get_design_var_values().values()])
        lb, ub = self._bounds("design_var", self._dvs)
        cl, cu = self._bounds("constraint", self._con_names)
        driver = self

        class Callbacks:
            def objective(self, x):
                return driver._evaluate(x)[0]

            def constraints(self, x):
                return driver._evaluate(x)[1]

            def gradient(self, x):
                return driver._jacobian(x)[0]

            def jacobian(self, x):
                return driver._jacobian(x)[1:].ravel()

            def intermediate(self, alg_mod, iter_count, *args):
                driver.iterations = int(iter_count)
                return True

        nlp = cyipopt.Problem(n=len(x0), m=len(cl), problem_obj=Callbacks(), lb=lb, ub=ub, cl=cl, cu=cu)
        for key, value in {**self.DEFAULTS, **self.opt_settings}.items():
            nlp.add_option(key, value)
        try:
            x, info = nlp.solve(x0)
        finally:
            nlp.close()  # IPOPT writes its output file out when it is freed
        self.status, self.message = int(info["status"]), info["status_msg"].decode() \
            if isinstance(info["status_msg"], bytes) else str(info["status_msg"])
        if self.aborted:
            raise OptimizationAborted(self.aborted)
        self._evaluate(x)  # leave the model at IPOPT's answer
        self.fail = self.status not in (0, 1)  # 1 = solved to IPOPT's acceptable level
        return self.fail

    def _bounds(self, kind, names):
        bounds = self._autoscaler.get_bounds_scaling(kind)
        lo, hi = [], []
        for name in names:
            b = bounds[name]
            size = (self._designvars if kind == "design_var" else self._cons)[name]["size"]
            eq = getattr(b, "equals", None)
            lower = eq if eq is not None else b.lower
            upper = eq if eq is not None else b.upper
            lo.append(np.full(size, -INF) if lower is None else np.maximum(np.broadcast_to(lower, size), -INF))
            hi.append(np.full(size, INF) if upper is None else np.minimum(np.broadcast_to(upper, size), INF))
        if not names:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(lo).astype(float), np.concatenate(hi).astype(float)

    def _evaluate(self, x):
        """(objective, constraints) at x, driver-scaled; a failed point raises
        CyIpoptEvaluationError, on which IPOPT cuts its step back."""
        import cyipopt
        if self._x_eval is None or not np.array_equal(x, self._x_eval):
            self._x_eval = np.array(x, copy=True)
            self._vectors["design_var"].set_data(x, driver_scaling=True)
            self._set_design_vars(driver_scaling=True)
            self._point_failure = None
            self._swallow_failures = True
            try:
                with RecordingDebugging(self._get_name(), self.iter_count, self):
                    self.iter_count += 1
                    self._run_solve_nonlinear()
            finally:
                self._swallow_failures = False
            self._failed = self._point_failure is not None
            if not self._failed:
                self._f = float(self.get_objective_values()[self._obj][0])
                cons = self.get_constraint_values()
                self._c = np.concatenate([np.atleast_1d(cons[n]) for n in self._con_names]) \
                    if self._con_names else np.zeros(0)
            self._report(self._point_failure)
        if self._failed:
            raise cyipopt.CyIpoptEvaluationError(self._point_failure)
        return self._f, self._c

    def _jacobian(self, x):
        """Rows: objective, then the constraints; driver-scaled. A failed gradient stops IPOPT
        (CyIpoptEvaluationError in a gradient callback is IPOPT's "invalid number" exit)."""
        import cyipopt
        if self._x_jac is None or not np.array_equal(x, self._x_jac):
            self._evaluate(x)
            self.gradient_evaluations += 1
            self._gradient_point = np.array(x, dtype=float)
            try:
                self._jac = np.atleast_2d(self._compute_totals(of=[self._obj] + self._con_names, wrt=self._dvs,
                                                               return_format="array"))
            except OptimizationAborted:
                raise cyipopt.CyIpoptEvaluationError(self.aborted) from None
            self._x_jac = np.array(x, copy=True)
        return self._jac
