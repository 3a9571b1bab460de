"""OpenMDAO drivers of `tsto optimize`, one model interface and one bookkeeping for all of them.

A base module of the package (it imports nothing of tsto_mdo), so that the trajectories'
optimal-control reference (trajectory/upper_stage_dymos.py) uses the IPOPT driver without
importing the drivers package above it.

Each driver calls its optimizer library directly, through that library's public API, with
the callbacks of :class:`_ModelDriver` (one evaluation and one Jacobian code path):

- :class:`BackoffScipyOptimizeDriver`: SciPy (SLSQP, COBYLA) through ``scipy.optimize.minimize``;
- :class:`IpoptDriver`: IPOPT through ``cyipopt``;
- :class:`BookkeepingPyOptSparseDriver`: any pyOptSparse optimizer through ``pyoptsparse.Optimization``.

Every driver calls ``on_evaluation(failed=None | message)`` after each model evaluation the
optimizer asks for (not the finite-difference runs inside a gradient), keeps the failures in
``failures`` and counts ``gradient_evaluations``.

A failed evaluation (``om.AnalysisError``) is an infeasible point, never a good one in
disguise, told to each optimizer the way it takes it:

- IPOPT (cyipopt): ``CyIpoptEvaluationError``, on which IPOPT cuts its step back;
- pyOptSparse: its fail flag (``fail = 1``), which its IPOPT and SNOPT act on;
- the optimizers with no such flag (SciPy's SLSQP and COBYLA; pyOptSparse's SLSQP, CONMIN and
  PSQP, which ignore it): values worse, in every term of a merit function, than at the
  iterate the step started from (the point of the last gradient): objective
  f_k + 1 + |f_k|, every constraint one (scaled) unit further out of its bounds than there.
  SLSQP's line search compares the L1 merit f + sum(mu_i |violation_i|) (Kraft 1988, the
  algorithm of both SLSQP versions), so for any multipliers the failed step is rejected, and
  shrunk by the search's quadratic fit, at least to a tenth, never to nothing: the search
  neither takes the failed point nor stops (tests/test_optimize.py shows both on a model
  that fails past a cliff, from a feasible and from an infeasible start).

A failed *gradient* stops the run: the optimizer has accepted the point and cannot step
without a derivative. It is taken again by differences in the scaled design variables,
one-sided where a side cannot be analysed (a point next to a region the model cannot analyse:
the baseline's coast-below-80-km cliff); if even that fails, the run ends with the reason in
``aborted`` and the best feasible design evaluated so far is kept by the caller. A gradient is
never reused from another point.

The model's finite differences step each design variable relatively (``rel_avg``: fd_step x
|x|). For a variable at or next to zero that step collapses to OpenMDAO's minimum, 1e-12, and
the "derivative" is integrator noise over 1e-12 (measured on the free-ascent closure at the
thesis ascent, pull-up delay and extra alpha both 0: d downrange/d delay = -7.6e8 m/s and
d downrange/d extra alpha = -6.4e7 m/deg, against -2.0e3 m/deg by a 0.02 deg step; SLSQP then
stopped with "inequality constraints incompatible"). At such a point (a variable within
``NEAR_ZERO`` of its range from 0) the whole gradient is taken by the differences in the scaled
design variables instead (central, step ``fallback_step`` of the bounds), when the driver is
told that the model steps relatively (``relative_fd_step``, set by tsto optimize).

What of OpenMDAO is used. Public: ``Problem.set_val`` / ``compute_totals`` (design variables
in, derivatives out, driver-scaled), ``System.get_design_vars`` / ``get_constraints`` /
``get_objectives`` (their metadata: names, sizes, ``scaler``/``adder``), ``Driver.autoscaler``
(scaled bounds), ``get_design_var_values`` / ``get_objective_values`` /
``get_constraint_values``, ``supports``, ``options``, ``System.run_solve_nonlinear`` (one
model run), ``openmdao.core.driver.DriverResult.track_stats`` (the decorator that counts a
driver's model runs in ``driver.result.model_evals``, as OpenMDAO's own drivers count them)
and ``openmdao.core.driver.RecordingDebugging`` (the context in which OpenMDAO's own drivers
run and record one iteration). The extension points of OpenMDAO's driver template
(``openmdao scaffold --base=Driver``): ``run``, ``_setup_driver`` (where the driver keeps its
problem), ``_get_name``. No private member of OpenMDAO is used (:data:`OPENMDAO_PRIVATE` is
empty); tests on behaviour (tests/test_optimize_internals.py) fail if what the drivers count
on changes.
"""
from __future__ import annotations

import weakref

import numpy as np
import openmdao.api as om
from openmdao.core.driver import Driver, DriverResult, RecordingDebugging

# (class, member, why no public path exists) of each private OpenMDAO member used: none.
# tests/test_optimize_internals.py fails if the source uses one that is not listed.
OPENMDAO_PRIVATE: tuple[tuple[type, str, str], ...] = ()

INF = 1e20  # IPOPT's and pyOptSparse's "no bound" (IPOPT's nlp_{lower,upper}_bound_inf: +-1e19)
# a design variable closer to 0 than this fraction of its scaled range has no usable relative
# finite-difference step (see the module docstring)
NEAR_ZERO = 1e-3


class OptimizationAborted(RuntimeError):
    """The optimizer cannot go on (a gradient failed at a point it accepted). Raised inside an
    optimizer's callback, caught by the driver's own ``run`` (``aborted`` says why)."""


class _ModelDriver(Driver):
    """The model as an optimizer sees it: x (driver-scaled) -> objective, constraints and
    their Jacobian, with the failure handling and bookkeeping of the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for key in ("optimization", "inequality_constraints", "equality_constraints",
                    "two_sided_constraints", "gradients"):  # as the driver template sets them
            self.supports[key] = True
        self.supports["integer_design_vars"] = False
        # its totals (Problem.compute_totals of the driver's own names) take the driver's total
        # coloring, declared or fixed: without this, use_fixed_coloring refuses the driver
        self.supports["simultaneous_derivatives"] = True
        self.opt_settings: dict = {}  # the optimizer's own options, by its names
        self.on_evaluation = None  # callback(failed=None | message)
        self.failures: list[str] = []  # every failed evaluation's message
        self.gradient_evaluations = 0
        self.one_sided_gradients = 0  # gradients taken by _differences after the model's failed
        self.near_zero_gradients = 0  # gradients taken so because a variable sits at 0 (NEAR_ZERO)
        self.relative_fd_step = False  # the model's finite differences step relatively (rel_avg)
        self.fallback_step = 1e-3  # its step in the driver-scaled design variables
        self.fallback_runs = 0  # model runs of _differences
        self.aborted: str | None = None  # why the run was stopped, if it was
        self.iterations: int | None = None  # the optimizer's own count, where it tells it
        self.status: int | None = None
        self.message = ""
        self._prob = None
        self._x_eval = self._x_jac = None
        self._f = self._c = self._jac = None
        self._at_jac = None  # (f, c) at the last gradient point: what a failed point is worse than
        self._failure: str | None = None

    # ------------------------------------------------------------------ set-up (public metadata)
    def _setup_driver(self, problem):
        super()._setup_driver(problem)
        self._prob = weakref.ref(problem)
        model = problem.model
        self._dv_meta = model.get_design_vars(get_sizes=True)
        self._con_meta = model.get_constraints(get_sizes=True)
        self._obj = next(iter(model.get_objectives()))
        self._dvs, self._con_names = list(self._dv_meta), list(self._con_meta)

    def _bounds(self, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """Driver-scaled lower and upper bounds of the design variables or the constraints
        (an equality: both its value), +-INF where there is none."""
        meta = self._dv_meta if kind == "design_var" else self._con_meta
        bounds = self.autoscaler.get_bounds_scaling(kind)
        lo, hi = [np.zeros(0)], [np.zeros(0)]
        for name, m in meta.items():
            b, size = bounds[name], m["size"]
            eq = getattr(b, "equals", None)
            lower, upper = (eq, eq) if eq is not None else (b.lower, b.upper)
            lo.append(np.full(size, -INF) if lower is None else np.maximum(np.broadcast_to(lower, size), -INF))
            hi.append(np.full(size, INF) if upper is None else np.minimum(np.broadcast_to(upper, size), INF))
        return np.concatenate(lo).astype(float), np.concatenate(hi).astype(float)

    def _x0(self) -> np.ndarray:
        values = self.get_design_var_values(driver_scaling=True)
        return np.concatenate([np.atleast_1d(values[n]) for n in self._dvs]).astype(float)

    # ---------------------------------------------------------------------------- the model
    def _set_x(self, x) -> None:
        """Driver-scaled x -> the model's design variables. OpenMDAO's documented scaling
        (add_design_var): scaled = (value + adder) x scaler, in the design variable's units,
        with ref/ref0 folded into its metadata's ``total_scaler``/``total_adder``."""
        prob, i = self._prob(), 0
        for name, meta in self._dv_meta.items():
            n = meta["size"]
            scaler = 1.0 if meta["total_scaler"] is None else meta["total_scaler"]
            adder = 0.0 if meta["total_adder"] is None else meta["total_adder"]
            full = np.array(prob.get_val(name, units=meta["units"]), dtype=float)
            flat = full.reshape(-1)  # (the variable's shape, e.g. Dymos' (n, 1) controls)
            indices = meta["indices"]  # an OpenMDAO indexer: called, the flat indices (as OpenMDAO sets them)
            flat[slice(None) if indices is None else indices()] = np.asarray(x[i:i + n], dtype=float) / scaler - adder
            prob.set_val(name, full, units=meta["units"])
            i += n

    @DriverResult.track_stats(kind="model")
    def _run_model(self) -> None:
        """One model run, counted in ``result.model_evals``; AnalysisError if the model cannot
        be analysed there. (Not Problem.run_model, the user's entry point: each call records
        the model's options to every recorder again.)"""
        self._prob().model.run_solve_nonlinear()

    def _values(self) -> tuple[float, np.ndarray]:
        f = float(np.atleast_1d(self.get_objective_values()[self._obj])[0])
        cons = self.get_constraint_values()
        c = np.concatenate([np.atleast_1d(cons[n]) for n in self._con_names]).astype(float) \
            if self._con_names else np.zeros(0)
        return f, c

    def _evaluate(self, x):
        """(objective, constraints), driver-scaled, at x; None where the model fails (the
        reason in ``_failure``). Each new x is one evaluation: recorded and reported."""
        x = np.array(x, dtype=float)
        if self._x_eval is None or not np.array_equal(x, self._x_eval):
            self._x_eval = x
            self._set_x(x)
            self._failure = None
            try:
                with RecordingDebugging(self._get_name(), self.iter_count, self):
                    self.iter_count += 1
                    self._run_model()
            except om.AnalysisError as exc:
                self._failure = str(exc)
            else:
                self._f, self._c = self._values()
            self._report(self._failure)
        return None if self._failure is not None else (self._f, self._c)

    def _start(self) -> np.ndarray:
        """The start point, evaluated: AnalysisError if it cannot be analysed."""
        x0 = self._x0()
        self._x_eval = self._x_jac = None
        if self._evaluate(x0) is None:
            raise om.AnalysisError(f"the starting design cannot be analysed: {self._failure}")
        self._at_jac = (self._f, self._c)  # what a failed point is worse than until a gradient is taken
        return x0

    def _report(self, failed: str | None) -> None:
        if failed is not None:
            self.failures.append(failed)
        if self.on_evaluation is not None:
            self.on_evaluation(failed=failed)

    def _failed_values(self) -> tuple[float, np.ndarray]:
        """What an optimizer without a fail flag is told at a failed point: worse than the
        step's start (the last gradient point) in the objective and in every constraint's
        violation, by one scaled unit (module docstring)."""
        f_k, c_k = self._at_jac
        cl, cu = self._bounds("constraint")
        c = np.where(c_k > cu, c_k + 1.0, np.where(c_k < cl, c_k - 1.0, np.where(cu < INF, cu + 1.0, cl - 1.0)))
        return f_k + 1.0 + abs(f_k), c

    # ------------------------------------------------------------------------- derivatives
    def _derivatives(self, x) -> np.ndarray:
        """Rows: objective, then the constraints; driver-scaled, at x. OptimizationAborted
        if it cannot be taken there (``aborted`` says why)."""
        x = np.array(x, dtype=float)
        if self._x_jac is None or not np.array_equal(x, self._x_jac):
            if self._evaluate(x) is None:  # the optimizers differentiate at accepted points only
                self._abort("the optimizer asked for the gradient at a point that failed")
            at = (self._f, self._c)
            self.gradient_evaluations += 1
            self._jac = self._gradient(x)
            self._x_jac, self._at_jac = x, at
        return self._jac

    def _abort(self, why: str, cause: Exception | None = None):
        self.aborted = why
        raise OptimizationAborted(why) from cause

    def _gradient(self, x) -> np.ndarray:
        if self.relative_fd_step and self._near_zero():  # no usable relative step
            try:
                return self._differences(x, retake=False)
            except om.AnalysisError as exc:
                self.failures.append(f"gradient: {exc}")
                self._abort(f"a finite-difference step of the gradient failed ({exc})", exc)
        try:
            return self._totals()
        except om.AnalysisError as exc:
            self.failures.append(f"gradient: {exc}")
            error = exc
        try:
            return self._differences(x)
        except om.AnalysisError as exc:
            self._abort(f"a finite-difference step of the gradient failed ({error}; {exc})", exc)

    def _totals(self) -> np.ndarray:
        jac = self._prob().compute_totals(of=[self._obj] + self._con_names, wrt=self._dvs,
                                          return_format="array", driver_scaling=True)
        return np.atleast_2d(jac)

    def _near_zero(self) -> bool:
        """Whether a design variable sits within NEAR_ZERO of its scaled range from 0."""
        values = self.get_design_var_values(driver_scaling=False)
        for name, meta in self._dv_meta.items():
            scaler = 1.0 if meta["total_scaler"] is None else np.abs(meta["total_scaler"])
            if np.any(np.mean(np.abs(values[name])) * scaler < NEAR_ZERO):
                return True
        return False

    def _run_at(self, x) -> tuple[float, np.ndarray]:
        self._set_x(x)
        self.fallback_runs += 1
        self._run_model()  # raises AnalysisError (not an evaluation: nothing to record)
        f, c = self._values()
        return np.concatenate([[f], c])

    def _differences(self, x0, retake=True) -> np.ndarray:
        """The Jacobian by differences in the driver-scaled design variables, step
        ``fallback_step``: central where both sides can be analysed, one-sided where only one
        can (next to a region the model cannot analyse), AnalysisError where neither can.
        Used when the model's own finite differences step into such a region (``retake``),
        or instead of them at a variable next to zero (not ``retake``: its side runs then
        stand for the model's central differences in optimize()'s count)."""
        h = self.fallback_step
        f0 = self._run_at(x0)  # (failed differences may have left the model elsewhere)
        jac = np.empty((f0.size, x0.size))
        try:
            for j in range(x0.size):
                side = {}
                for sign in (1.0, -1.0):
                    x = x0.copy()
                    x[j] += sign * h
                    try:
                        side[sign] = self._run_at(x)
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

    def _finish(self, x) -> None:
        """Leave the model at the optimizer's answer."""
        self._evaluate(x)


class BackoffScipyOptimizeDriver(_ModelDriver):
    """SciPy's SLSQP or COBYLA (``scipy.optimize.minimize``); a failed point is worse than the
    step's start (module docstring). ``opt_settings``: the method's options by SciPy's names."""

    def _declare_options(self):
        self.options.declare("optimizer", default="SLSQP", values=["SLSQP", "COBYLA"])
        self.options.declare("maxiter", default=200, types=int, lower=1)
        self.options.declare("tol", default=1e-6, types=float, lower=0.0)
        self.options.declare("disp", default=False, types=bool)

    def _get_name(self):
        return "ScipyOptimize_" + self.options["optimizer"]

    def run(self):
        from scipy.optimize import Bounds, minimize
        self.aborted, self.iterations, self.message = None, None, ""
        x0 = self._start()
        lb, ub = self._bounds("design_var")
        cl, cu = self._bounds("constraint")
        method = self.options["optimizer"]
        eq = cl == cu
        # SciPy's g(x) >= 0 rows, in ScipyOptimizeDriver's order (per entry: upper, then lower):
        # (row of c, sign, bound)
        rows = [(i, sign, bound) for i in np.flatnonzero(~eq)
                for sign, bound in ((-1.0, cu[i]), (1.0, cl[i])) if abs(bound) < INF]
        idx, sign, bound = (np.array([r[k] for r in rows]) for k in range(3)) if rows else (np.zeros(0, int),) * 3

        def values(x):
            at = self._evaluate(x)
            return self._failed_values() if at is None else at

        def g(x):  # SciPy's convention: satisfied where >= 0
            return sign * (values(x)[1][idx] - bound)

        def dg(x):
            return sign[:, None] * self._derivatives(x)[1:][idx]

        cons = [{"type": "ineq", "fun": g} | ({"jac": dg} if method == "SLSQP" else {})]
        if eq.any():
            cons.append({"type": "eq", "fun": lambda x: values(x)[1][eq] - cl[eq],
                         "jac": lambda x: self._derivatives(x)[1:][eq]})
        options = {"maxiter": self.options["maxiter"], "disp": self.options["disp"], **self.opt_settings}
        try:
            res = minimize(lambda x: values(x)[0], x0, method=method, tol=self.options["tol"],
                           jac=(lambda x: self._derivatives(x)[0]) if method == "SLSQP" else None,
                           bounds=Bounds(np.where(lb > -INF, lb, -np.inf), np.where(ub < INF, ub, np.inf)),
                           constraints=cons, options=options)
        except OptimizationAborted:
            return True
        self.iterations = int(getattr(res, "nit", 0)) if hasattr(res, "nit") else None
        self.status, self.message = int(res.status), str(res.message)
        self._finish(res.x)
        return not res.success


class IpoptDriver(_ModelDriver):
    """IPOPT (cyipopt) over the problem's design variables, objective and constraints.

    ``opt_settings``: IPOPT options by IPOPT's names. Defaults as OpenMDAO's
    pyOptSparseDriver gives IPOPT (limited-memory Hessian, OpenMDAO's ref scaling only,
    MUMPS), so that the two IPOPT paths run the same algorithm. ``iterations``: IPOPT's own
    count (its intermediate callback); ``status``/``message``: its exit status."""

    DEFAULTS = {"hessian_approximation": "limited-memory", "nlp_scaling_method": "user-scaling",
                "linear_solver": "mumps", "print_level": 0, "file_print_level": 5, "print_user_options": "yes",
                "sb": "yes"}  # sb: no banner

    def _get_name(self):
        return "IPOPT"

    def run(self):
        import cyipopt
        self.aborted, self.iterations = None, 0
        x0 = self._start()  # a failing start point raises here, before IPOPT
        lb, ub = self._bounds("design_var")
        cl, cu = self._bounds("constraint")
        driver = self

        def evaluated(x):
            at = driver._evaluate(x)
            if at is None:  # IPOPT cuts its step back
                raise cyipopt.CyIpoptEvaluationError(driver._failure)
            return at

        def jacobian(x):  # a failed gradient stops IPOPT ("invalid number" in a derivative)
            try:
                return driver._derivatives(x)
            except OptimizationAborted:
                raise cyipopt.CyIpoptEvaluationError(driver.aborted) from None

        class Callbacks:
            def objective(self, x):
                return evaluated(x)[0]

            def constraints(self, x):
                return evaluated(x)[1]

            def gradient(self, x):
                return jacobian(x)[0]

            def jacobian(self, x):
                return jacobian(x)[1:].ravel()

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
        msg = info["status_msg"]
        self.status, self.message = int(info["status"]), msg.decode() if isinstance(msg, bytes) else str(msg)
        if self.aborted:
            return True
        self._finish(x)
        return self.status not in (0, 1)  # 1 = solved to IPOPT's acceptable level


class BookkeepingPyOptSparseDriver(_ModelDriver):
    """Any pyOptSparse optimizer (``pyoptsparse.Optimization`` and ``OPT``). A failed point
    returns pyOptSparse's fail flag (1), with the values of :meth:`_failed_values` for the
    optimizers that ignore the flag; a failed gradient stops the run. ``opt_settings``: the
    optimizer's options by pyOptSparse's names (its output file among them)."""

    # exit codes that mean converged, as OpenMDAO's pyOptSparseDriver reads them (SLSQP: its
    # informs, 0 only)
    CONVERGED = {"IPOPT": {0, 1}, "PSQP": {1, 2, 3, 4}, "SLSQP": {0}}

    def _declare_options(self):
        self.options.declare("optimizer", default="SLSQP", types=str)

    def _get_name(self):
        return "pyOptSparse_" + self.options["optimizer"]

    def run(self):
        import pyoptsparse
        self.aborted, self.message = None, ""
        x0 = self._start()
        lb, ub = self._bounds("design_var")
        cl, cu = self._bounds("constraint")

        def objfun(xdict):
            at = self._evaluate(xdict["x"])
            f, c = self._failed_values() if at is None else at
            return {"f": f, "c": c}, int(at is None)

        def sens(xdict, funcs):
            jac = self._derivatives(xdict["x"])
            return {"f": {"x": jac[0]}, "c": {"x": jac[1:]}}, 0

        prob = pyoptsparse.Optimization(self.options["optimizer"], objfun)
        prob.addVarGroup("x", x0.size, "c", value=x0, lower=lb, upper=ub)
        if cl.size:
            prob.addConGroup("c", cl.size, lower=cl, upper=cu)
        prob.addObj("f")
        opt = pyoptsparse.OPT(self.options["optimizer"], options=dict(self.opt_settings))
        try:
            sol = opt(prob, sens=sens)
        except OptimizationAborted:
            return True
        inform = sol.optInform
        self.status = None if inform is None else int(inform.value)
        self.message = "" if inform is None else str(inform.message)
        self._finish(np.array([sol.xStar["x"]]).ravel())
        ok = self.CONVERGED.get(self.options["optimizer"])
        return self.status is not None and (self.status not in ok if ok else self.status > 2)
