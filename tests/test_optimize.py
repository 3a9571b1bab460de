"""Optimizers: choice by library and algorithm, options, availability, failed
points and gradients, one bookkeeping for every driver, one feasibility tolerance.

IPOPT (PyPI cyipopt-wheels, installed by `make test`) runs for real; pyOptSparse tests skip
when it is not importable (it has no PyPI wheel)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest

from regression import regression
from tsto_mdo.case import CaseError, dump_case, load_case
from tsto_mdo.cli import main as cli_main
from tsto_mdo.drivers.optimize import build_optimization_problem, optimize
from tsto_mdo.optimizer_drivers import BackoffScipyOptimizeDriver, BookkeepingPyOptSparseDriver, IpoptDriver
from tsto_mdo.drivers.optimizers import resolve_optimizer

CASES = Path(__file__).resolve().parents[1] / "cases"
BASE = (CASES / "optimize_baseline.toml").as_posix()


def _has(module: str) -> bool:
    try:
        __import__(module)
        return True
    except ImportError:
        return False


needs_ipopt = pytest.mark.skipif(not _has("cyipopt"), reason="cyipopt not installed (pip install 'tsto-mdo[opt]')")
needs_pyoptsparse = pytest.mark.skipif(not _has("pyoptsparse"), reason="pyOptSparse not installed")


def _case(tmp_path, body: str, name="c.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'extends = "{BASE}"\n' + body)
    return path


# ----------------------------------------------------------------- choosing the optimizer
def test_library_algorithm_and_the_old_names(tmp_path):
    def choice(body):
        return resolve_optimizer(load_case(_case(tmp_path, "[optimize]\n" + body)).optimize)

    slsqp = choice('library = "scipy"\nalgorithm = "SLSQP"\n')
    assert (slsqp.algorithm.library, slsqp.algorithm.name) == ("scipy", "SLSQP")
    assert slsqp.settings == {"maxiter": 30, "tol": 1e-4}
    cob = choice('library = "scipy"\nalgorithm = "COBYLA"\n')
    assert (cob.algorithm.name, cob.settings["catol"]) == ("COBYLA", 1e-4)  # its constraint tolerance
    assert choice('library = "scipy"\nalgorithm = "slsqp"\n').algorithm.name == "SLSQP"
    with pytest.raises(CaseError, match="offers SLSQP, COBYLA"):
        choice('library = "scipy"\nalgorithm = "IPOPT"\n')
    # the old key and its old values: refused, naming what to write (tsto_mdo.case.RENAMED_KEYS)
    with pytest.raises(CaseError, match="key 'optimize.driver' was renamed: it is now 'optimize.library' "
                                        'with library = "scipy", algorithm = "SLSQP"'):
        choice('driver = "slsqp"\n')
    with pytest.raises(CaseError, match="it is now 'optimize.library'$"):
        choice('driver = "ipopt"\n')
    with pytest.raises(CaseError, match="not an option of SciPy SLSQP; allowed: ftol, maxiter$"):
        choice('library = "scipy"\n[optimize.options]\nacc = 1e-6\n')
    with pytest.raises(CaseError, match="set by tsto optimize itself"):
        choice('library = "scipy"\n[optimize.options]\nmaxiter = 5\n')
    with pytest.raises(CaseError, match="optimize.options.x = \\[1\\]: expected a finite number"):
        choice('[optimize.options]\nx = [1]\n')
    # the options table survives dump_case -> load_case (optimum.toml)
    cfg = load_case(_case(tmp_path, '[optimize]\nlibrary = "scipy"\n[optimize.options]\nftol = 1e-7\n'))
    back = tmp_path / "back.toml"
    back.write_text(dump_case(cfg))
    assert load_case(back).optimize.options == {"ftol": 1e-7}
    assert resolve_optimizer(cfg.optimize).settings["ftol"] == 1e-7


@needs_ipopt
def test_ipopt_options_are_checked_by_ipopt(tmp_path, capsys):
    cfg = load_case(_case(tmp_path, '[optimize]\nlibrary = "ipopt"\n[optimize.options]\n'
                                    'mu_strategy = "adaptive"\nbound_push = 1\nhonor_original_bounds = true\n'))
    c = resolve_optimizer(cfg.optimize)
    assert c.algorithm.name == "IPOPT"
    # IPOPT's own names; a TOML integer for a real option becomes a real, true -> "yes"
    assert c.settings == {"max_iter": 30, "tol": 1e-4, "constr_viol_tol": 1e-4, "mu_strategy": "adaptive",
                          "bound_push": 1.0, "honor_original_bounds": "yes"}
    assert isinstance(c.settings["bound_push"], float)
    bad = _case(tmp_path, '[optimize]\nlibrary = "ipopt"\n[optimize.options]\nprint_level = 99\n', "bad.toml")
    assert cli_main(["optimize", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "optimize.options.print_level = 99" in err and "0 <= (5) <= 12" in err  # IPOPT's range
    bad.write_text(f'extends = "{BASE}"\n[optimize]\nlibrary = "ipopt"\n[optimize.options]\n'
                   '"Major iterations limit" = 3\n')
    assert cli_main(["optimize", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "It is not a valid option" in capsys.readouterr().err


@needs_pyoptsparse
def test_pyoptsparse_options_are_named_per_algorithm(tmp_path, capsys):
    def choice(body):
        return resolve_optimizer(load_case(_case(tmp_path, '[optimize]\nlibrary = "pyoptsparse"\n' + body)).optimize)

    assert choice('algorithm = "SLSQP"\n').settings == {"MAXIT": 30, "ACC": 1e-4}
    assert choice('algorithm = "IPOPT"\n').settings == {"max_iter": 30, "tol": 1e-4, "constr_viol_tol": 1e-4}
    assert choice('algorithm = "CONMIN"\n').settings == {"ITMAX": 30, "DELFUN": 1e-4}
    # SNOPT's names are not SLSQP's (pyOptSparse itself says so)
    bad = _case(tmp_path, '[optimize]\nlibrary = "pyoptsparse"\nalgorithm = "SLSQP"\n[optimize.options]\n'
                          '"Major iterations limit" = 3\n', "bad.toml")
    assert cli_main(["optimize", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "not a valid SLSQP option" in capsys.readouterr().err


# ------------------------------------------------- not installed: exit 2 before the set-up
@pytest.fixture
def no_setup(monkeypatch):
    """Building the Mission fails the test: the check must come first."""
    def boom(*args, **kwargs):
        raise AssertionError("the model was set up before the optimizer was checked")
    monkeypatch.setattr("tsto_mdo.drivers.optimize.Mission", boom)


@pytest.mark.parametrize("body,module,says", [
    ('library = "ipopt"\n', "cyipopt", "pip install 'tsto-mdo[opt]'"),
    ('library = "pyoptsparse"\nalgorithm = "IPOPT"\n', "pyoptsparse", "github.com/mdolab/pyoptsparse"),
    ('library = "pyoptsparse"\nalgorithm = "SNOPT"\n', "pyoptsparse", "needs pyOptSparse"),
])
def test_missing_optimizer_exits_2_with_what_to_install(tmp_path, capsys, monkeypatch, no_setup, body, module, says):
    monkeypatch.setitem(sys.modules, module, None)  # import -> ImportError, as on a machine without it
    path = _case(tmp_path, "[optimize]\n" + body)
    assert cli_main(["optimize", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err


@needs_pyoptsparse
def test_optimizer_missing_from_the_pyoptsparse_build_exits_2(tmp_path, capsys, no_setup):
    import pyoptsparse
    try:
        pyoptsparse.OPT("SNOPT")
        pytest.skip("this pyOptSparse has SNOPT")
    except Exception:
        pass
    path = _case(tmp_path, '[optimize]\nlibrary = "pyoptsparse"\nalgorithm = "SNOPT"\n')
    assert cli_main(["optimize", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "was built without it (SNOPT is licensed" in capsys.readouterr().err


# ------------------------------------------ option types and design variables at set-up
@pytest.mark.parametrize("body,says,value", [
    # SciPy's documented types (scipy.optimize.show_options): SLSQP ftol and COBYLA rhobeg are floats
    ('[optimize.options]\nftol = "tight"\n', "optimize.options.ftol = 'tight': SciPy SLSQP expects a number", None),
    ('[optimize.options]\nftol = true\n', "optimize.options.ftol = True: SciPy SLSQP expects a number", None),
    ('[optimize]\nalgorithm = "COBYLA"\n[optimize.options]\nrhobeg = "x"\n',
     "optimize.options.rhobeg = 'x': SciPy COBYLA expects a number", None),
    ('[optimize]\nalgorithm = "COBYLA"\n[optimize.options]\nrhobeg = 1\n', None, ("rhobeg", 1.0)),
    ('[optimize.options]\nftol = 1\n', None, ("ftol", 1.0)),  # a TOML integer for a float: a float
    # SLSQP's options for differences it takes itself, which it never does here
    ('[optimize.options]\neps = 1e-6\n', "optimize.options.eps: SciPy SLSQP uses it only when", None),
])
def test_scipy_option_types_are_checked_before_the_set_up(tmp_path, no_setup, body, says, value):
    cfg = load_case(_case(tmp_path, body))
    if says is None:
        key, expected = value
        got = resolve_optimizer(cfg.optimize).settings[key]
        assert got == expected and type(got) is float
    else:
        with pytest.raises(CaseError) as err:
            resolve_optimizer(cfg.optimize)
        assert str(err.value).startswith(says)


@needs_pyoptsparse
def test_pyoptsparse_option_types_are_its_own(tmp_path, no_setup):
    """pyOptSparse lists each optimizer's option types; those of IPOPT it passes through
    unchecked are checked by IPOPT (pyOptSparse 2.15.1 accepts mu_strategy = 3)."""
    def choice(body):
        return resolve_optimizer(load_case(_case(tmp_path, '[optimize]\nlibrary = "pyoptsparse"\n' + body)).optimize)
    with pytest.raises(CaseError, match="IPRINT = True: pyOptSparse SLSQP expects a value of type int"):
        choice('[optimize.options]\nIPRINT = true\n')
    assert choice('algorithm = "PSQP"\n[optimize.options]\nTOLC = 1\n').settings["TOLC"] == 1.0
    if _has("cyipopt"):
        with pytest.raises(CaseError, match="mu_strategy = 3: IPOPT does not accept it: .* of type String"):
            choice('algorithm = "IPOPT"\n[optimize.options]\nmu_strategy = 3\n')


def _two_design_variables(second: str) -> str:
    return ('[[optimize.design_variables]]\nname = "trajectory.staging_flight_path_angle_deg"\n'
            'lower = 65\nupper = 85\n\n[[optimize.design_variables]]\n' + second)


@pytest.mark.parametrize("body,says", [
    (_two_design_variables('name = "trajectory.staging_flight_path_angle_deg"\nlower = 70\nupper = 80\n'),
     "optimize.design_variables 'trajectory.staging_flight_path_angle_deg': listed twice"),
    (_two_design_variables('name = "upper_stage.propellant_mass_kg"\nlower = 4000\nupper = 7000\nref = -10\n'),
     "optimize.design_variables 'upper_stage.propellant_mass_kg': ref = -10.0 must be > 0"),
    (_two_design_variables('name = "upper_stage.propellant_mass_kg"\nlower = 7000\nupper = 4000\n'),
     "optimize.design_variables 'upper_stage.propellant_mass_kg': lower 7000.0 >= upper 4000.0"),
], ids=["twice", "negative ref", "bounds swapped"])
def test_bad_design_variables_exit_2_before_the_model_or_the_folder(tmp_path, capsys, no_setup, body, says):
    """(Before: OpenMDAO's RuntimeError "already exists" and ValueError "An upper bound is less
    than the lower", exit 3 after the set-up, with the output folder left behind.)"""
    from tsto_mdo.drivers.optimize import check_optimization
    path = _case(tmp_path, body)
    with pytest.raises(CaseError) as err:
        check_optimization(load_case(path))
    assert str(err.value).startswith(says)
    assert cli_main(["optimize", str(path), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.splitlines()[0] == f"tsto: bad case file: {path.resolve()}: {err.value}"
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------ failed points and gradients
class _Cliff(om.ExplicitComponent):
    """f = (x - 3)^2 and g = x, undefined (AnalysisError) for x > edge."""

    def initialize(self):
        self.options.declare("edge", 3.5)

    def setup(self):
        self.add_input("x", 0.0)
        self.add_output("f", 0.0)
        self.add_output("g", 0.0)
        self.declare_partials("*", "x")

    def compute(self, inputs, outputs):
        if inputs["x"][0] > self.options["edge"]:
            raise om.AnalysisError("beyond the cliff")
        outputs["f"] = (inputs["x"][0] - 3.0) ** 2
        outputs["g"] = inputs["x"][0]

    def compute_partials(self, inputs, partials):
        partials["f", "x"] = 2.0 * (inputs["x"][0] - 3.0)
        partials["g", "x"] = 1.0


def _cliff(driver, edge=3.5, constraint=False, fd=None):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", _Cliff(edge=edge), promotes=["*"])
    prob.model.add_design_var("x", lower=0.0, upper=10.0)
    prob.model.add_objective("f")
    if constraint:
        prob.model.add_constraint("g", upper=4.0)
    if fd is not None:
        prob.model.approx_totals(method="fd", step=fd, form="central")
    prob.driver = driver
    evaluations = []
    driver.on_evaluation = lambda failed=None: evaluations.append(failed)
    prob.setup()
    prob.set_val("x", 0.0)
    return prob, evaluations


DRIVERS = {
    "scipy SLSQP": lambda: BackoffScipyOptimizeDriver(optimizer="SLSQP", maxiter=50, tol=1e-8, disp=False),
    "ipopt": pytest.param(lambda: IpoptDriver(), marks=needs_ipopt),
    "pyoptsparse SLSQP": pytest.param(lambda: BookkeepingPyOptSparseDriver(optimizer="SLSQP"), marks=needs_pyoptsparse),
    "pyoptsparse IPOPT": pytest.param(lambda: BookkeepingPyOptSparseDriver(optimizer="IPOPT"), marks=needs_pyoptsparse),
}
OUTPUT_FILE = {"SLSQP": "IFILE", "IPOPT": "output_file"}  # pyOptSparse's option of its output file


@pytest.mark.parametrize("make", DRIVERS.values(), ids=DRIVERS.keys())
def test_every_driver_backs_off_the_cliff_and_counts_it(make, tmp_path, monkeypatch):
    """The first step from x = 0 along -f' = 6 lands past the cliff at 3.5: the driver records
    the failure, the optimizer backs off and still finds x = 3."""
    monkeypatch.chdir(tmp_path)  # pyOptSparse's default output folder would land here
    driver = make()
    if isinstance(driver, BookkeepingPyOptSparseDriver):
        name = driver.options["optimizer"]
        driver.opt_settings[OUTPUT_FILE[name]] = str(tmp_path / f"{name}.out")
    prob, evaluations = _cliff(driver)
    prob.run_driver()
    assert prob.get_val("x")[0] == pytest.approx(3.0, abs=1e-3)
    failed = [e for e in evaluations if e]
    assert failed and all("beyond the cliff" in e for e in failed)
    assert driver.failures == failed  # no gradient failed
    assert driver.gradient_evaluations >= 2 and len(evaluations) > driver.gradient_evaluations // 2


class _Spy:
    """The points a driver evaluates and differentiates, in order."""

    def __init__(self, driver):
        self.calls = []  # ("f" | "grad", x, failed)
        evaluate, jacobian = driver._evaluate, driver._derivatives

        def spy_evaluate(x):
            new = driver._x_eval is None or not np.array_equal(x, driver._x_eval)
            at = evaluate(x)
            if new:
                self.calls.append(("f", float(np.asarray(x)[0]), at is None))
            return at

        def spy_jacobian(x):
            self.calls.append(("grad", float(np.asarray(x)[0]), False))
            return jacobian(x)
        driver._evaluate, driver._derivatives = spy_evaluate, spy_jacobian


@pytest.mark.parametrize("start,lower", [(0.0, None), (0.0, 2.0)], ids=["feasible start", "infeasible start"])
def test_slsqp_failed_point_neither_stalls_nor_misleads_the_line_search(start, lower):
    """SciPy SLSQP from x = 0 steps along -f' to x = 6, past the cliff at 3.5 (f = (x - 3)^2,
    x in [0, 10]; "infeasible start": g = x >= 2 violated by 2 there). The failed point is told
    worse than the step's start in every term of SLSQP's merit (objective f_k + 1 + |f_k|, the
    constraint one unit further out); the line search then shrinks the step (Kraft's quadratic
    fit, at least to a tenth of it: not stalled), never differentiates at a failed point (not
    misled into accepting it), and the run converges to x = 3."""
    driver = BackoffScipyOptimizeDriver(optimizer="SLSQP", maxiter=50, tol=1e-8, disp=False)
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", _Cliff(), promotes=["*"])
    prob.model.add_design_var("x", lower=0.0, upper=10.0)
    prob.model.add_objective("f")
    if lower is not None:
        prob.model.add_constraint("g", lower=lower)
    prob.driver = driver
    prob.setup()
    prob.set_val("x", start)
    spy = _Spy(driver)
    assert prob.run_driver().success and driver.aborted is None
    assert prob.get_val("x")[0] == pytest.approx(3.0, abs=1e-4)
    calls = spy.calls
    failed = [i for i, c in enumerate(calls) if c[0] == "f" and c[2]]
    assert failed and all(calls[i][1] > 3.5 for i in failed)
    for i in failed:
        x_k = next(c[1] for c in reversed(calls[:i]) if c[0] == "grad")  # the step's start
        x_next = calls[i + 1][1]  # the line search's next trial
        assert calls[i + 1][0] == "f"
        ratio = (x_next - x_k) / (calls[i][1] - x_k)
        assert 0.1 - 1e-12 <= ratio < 1.0  # shrunk, not to nothing
    assert not any(c[0] == "grad" and c[1] > 3.5 for c in calls)


def test_direct_scipy_driver_takes_scipyoptimizedrivers_steps():
    """Same SLSQP, same scaled problem (ref0/ref design variables, a two-sided and a one-sided
    constraint, central differences): the same optimum in the same number of iterations as
    OpenMDAO's own ScipyOptimizeDriver (9 on this problem; x* found by both)."""
    def solve(driver):
        prob = om.Problem(reports=False)
        prob.model.add_subsystem("c", om.ExecComp(["f = (x[0]-3)**2 + (x[1]+1)**4 + x[0]*x[1] + 3*sin(x[2]) + x[2]**2",
                                                  "g = x[0] + x[1]**2 + x[2]", "h = x[0]*x[2]"], x=np.ones(3)),
                                 promotes=["*"])
        prob.model.add_design_var("x", lower=-5.0, upper=[5.0, 6.0, 7.0], ref0=-5.0, ref=5.0)
        prob.model.add_objective("f", ref=3.0)
        prob.model.add_constraint("g", lower=1.0, upper=2.0, ref=2.0)
        prob.model.add_constraint("h", upper=-0.5)
        prob.model.approx_totals(method="fd", step=1e-6, form="central")
        prob.driver = driver
        prob.setup()
        prob.set_val("x", [1.0, 0.5, -0.5])
        assert prob.run_driver().success
        return prob.get_val("x")
    theirs = om.ScipyOptimizeDriver(optimizer="SLSQP", maxiter=100, tol=1e-8, disp=False)
    ours = BackoffScipyOptimizeDriver(optimizer="SLSQP", maxiter=100, tol=1e-8, disp=False)
    assert solve(ours) == pytest.approx(solve(theirs), abs=1e-9)
    assert ours.iterations == 9  # SciPy's nit under ScipyOptimizeDriver: 9 as well (measured)


def test_failed_values_are_worse_than_the_step_start_in_every_term():
    """Objective f_k + 1 + |f_k|; each constraint one unit further out than at the step's
    start: out of the side it violates there, else out of its upper (or lower) bound."""
    driver = BackoffScipyOptimizeDriver(optimizer="SLSQP")
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", om.ExecComp(["f = x**2", "a = x", "b = -x", "w = 2*x"]), promotes=["*"])
    prob.model.add_design_var("x", lower=-10.0, upper=10.0)
    prob.model.add_objective("f")
    prob.model.add_constraint("a", upper=1.0)
    prob.model.add_constraint("b", lower=0.5)
    prob.model.add_constraint("w", lower=-1.0, upper=1.0)
    prob.driver = driver
    prob.setup()
    prob.final_setup()
    driver._at_jac = (-0.25, np.array([2.0, 0.0, 0.3]))  # a violates its upper by 1, b its lower by 0.5
    f, c = driver._failed_values()
    assert f == pytest.approx(-0.25 + 1.25)
    assert c == pytest.approx([3.0, -1.0, 2.0])  # a: 1 further above; b: 1 further below; w: over its upper


@pytest.mark.parametrize("make", [DRIVERS["scipy SLSQP"], DRIVERS["ipopt"]], ids=["scipy SLSQP", "ipopt"])
def test_gradient_next_to_the_cliff_is_one_sided_not_reused(make):
    """Minimum at the cliff's edge (x = 3, edge 3.0005): a central step of 0.01 there steps
    over it. The gradient is taken again one-sided (from the left), not copied from the
    last good point, and the optimizer converges at the edge."""
    driver = make()
    driver.fallback_step = 1e-4  # scaled: x in [0, 10] -> 1e-3
    prob, evaluations = _cliff(driver, edge=3.0005, fd=0.01)
    prob.run_driver()
    assert driver.one_sided_gradients >= 1 and driver.aborted is None
    assert any(f.startswith("gradient: ") and "beyond the cliff" in f for f in driver.failures)
    assert prob.get_val("x")[0] == pytest.approx(3.0, abs=2e-3)


@pytest.mark.parametrize("make", DRIVERS.values(), ids=DRIVERS.keys())
def test_gradient_that_cannot_be_taken_stops_the_run(make, tmp_path):
    """If neither side can be analysed the run stops with the reason (no stale gradient),
    whichever optimizer library is calling back."""
    driver = make()
    if isinstance(driver, BookkeepingPyOptSparseDriver):
        name = driver.options["optimizer"]
        driver.opt_settings[OUTPUT_FILE[name]] = str(tmp_path / f"{name}.out")
    prob, _ = _cliff(driver, edge=3.0005, fd=0.01)

    def both_sides_fail(x0, retake=True):
        raise om.AnalysisError("design variable entry 0: the model fails on both sides")
    driver._differences = both_sides_fail
    assert not prob.run_driver().success
    assert driver.aborted.startswith("a finite-difference step of the gradient failed")
    assert "both sides" in driver.aborted


# ----------------------------------------------------------- one feasibility tolerance
def test_optimizer_bounds_are_tightened_by_its_tolerance(tmp_path):
    """The optimizer converges to within `tolerance` (ref units) of its bounds, so it is given
    bounds that much inside the case's: its optimum then passes the strict checks."""
    cfg = load_case(_case(tmp_path, "[optimize]\ntolerance = 2e-4\n"))
    prob = build_optimization_problem(cfg, out_dir=tmp_path / "o")
    prob.final_setup()
    cons = prob.model.get_constraints()
    runway = cons["return:downrange_at_landing"]
    assert runway["upper"] == pytest.approx(-2e-3) and runway["units"] == "km"  # 2 m short of the runway
    assert cons["upper_stage:propellant_remaining"]["lower"] == pytest.approx(2e-3)  # 2 g left [kg]


# ---------------------------------------------------------------- optimize_baseline runs
def _short(tmp_path, body, iterations=3):
    return _case(tmp_path, f"[optimize]\n{body}max_iterations = {iterations}\n")


@pytest.mark.parametrize("body,algorithm,out_file", [
    ('library = "ipopt"\n', "IPOPT", "IPOPT.out"),
    pytest.param('library = "pyoptsparse"\nalgorithm = "SLSQP"\n', "SLSQP", "SLSQP.out", marks=needs_pyoptsparse),
    pytest.param('library = "pyoptsparse"\nalgorithm = "IPOPT"\n', "IPOPT", "IPOPT.out", marks=needs_pyoptsparse),
], ids=["ipopt", "pyoptsparse SLSQP", "pyoptsparse IPOPT"])
def test_short_run_bookkeeping_is_the_same_for_every_driver(tmp_path, monkeypatch, body, algorithm, out_file):
    """Three iterations of optimize_baseline: history, counts, iterations from the optimizer
    itself, its output file under --out (not the working directory), and an honest 'not a
    success' for a run stopped by the iteration limit."""
    if algorithm == "IPOPT" and not _has("cyipopt"):
        pytest.skip("cyipopt not installed")
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    res = optimize(_short(tmp_path, body), out, verbose=False)
    assert (out / out_file).stat().st_size > 500
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml", "out"]  # nothing in the cwd
    assert res.iterations == 3
    hist = (out / "optimization_history.csv").read_text().splitlines()
    assert len(hist) == res.evaluations + 1 and res.evaluations >= 4
    assert res.summary["optimization"]["evaluations"] == res.evaluations
    assert res.gradient_evaluations >= 3
    # the totals from the partials: each gradient differences the first-stage block (central:
    # two runs per column, at least the staging angle's), not the whole model per variable
    assert res.model_runs >= res.evaluations + 2 * res.gradient_evaluations
    assert (out / "convergence.png").stat().st_size > 10_000
    assert not res.success and "did not converge" in res.message
    # the best feasible evaluated design is the one reported (feasible: no violation)
    rows = [r for r in res.history if not r["failed"] and r["worst_violation"] <= 0.0]
    if rows:
        best = min(rows, key=lambda r: r["objective"])
        assert res.design["trajectory.staging_flight_path_angle_deg"] == best["trajectory.staging_flight_path_angle_deg"]


# design variables a little off the optimum of optimize_baseline with the rebuilt aero model:
# IPOPT converged to PMF 0.9061117 from the old model's near-optimum start (10 iterations) and
# to 0.9061132 from this one (6), at staging 81.77 deg, first-stage propellant on its 36000 kg
# bound, upper stage 5516.5 kg, steps -40.1 deg for 169.6 s then +5.06 deg (the old model's
# optimum, PMF 0.904596, lay at 34360 kg / 5391 kg: a start there now takes IPOPT 10 iterations)
OPTIMUM_PMF = 0.906112  # a regression value (tests/regression.py), rounded
OPTIMUM_PROVENANCE = ("tsto optimize cases/optimize_baseline.toml, IPOPT and SciPy SLSQP on the validated "
                      "aerodynamics, first pinned at commit ad92edc (2026-12-17)")
# the optimum of optimize_baseline.toml (81.77 deg, 36000 kg, 5516 kg, -40.11 deg, 169.8 s, 5.09 deg;
# SciPy SLSQP on the validated aerodynamics), rounded
NEAR_OPTIMUM = {"trajectory.staging_flight_path_angle_deg": 81.8, "first_stage.propellant_mass_kg": 35950.0,
                "upper_stage.propellant_mass_kg": 5520.0, "upper_stage.steering[0].aoa_deg": -40.1,
                "upper_stage.steering[0].duration_s": 170.0, "upper_stage.steering[1].aoa_deg": 5.1}


def _near_optimum(driver: str):
    from tsto_mdo.case import with_overrides
    keys = dict(NEAR_OPTIMUM)  # design-variable names are case keys
    return with_overrides(load_case(BASE), {**keys, "optimize.library": driver})


def _check_optimum(res, out: Path, abs_pmf=3e-6):
    s = res.summary
    assert res.success, res.report
    assert all(row["passed"] for row in s["constraints"])  # as `tsto run optimum.toml` checks
    assert s["return"]["downrange_at_landing_km"] <= 0.0 and s["upper_stage"]["propellant_remaining_kg"] >= 0.0
    assert s["upper_stage"]["orbit"]["reached"]
    # a change: the model's optimum moved (the model changed) or the optimizer stopped elsewhere
    assert s["upper_stage"]["propellant_mass_fraction"] == regression(OPTIMUM_PMF, abs=abs_pmf,
                                                                      provenance=OPTIMUM_PROVENANCE)
    from tsto_mdo.drivers.run_case import run_case
    again = run_case(load_case(res.optimum_case), plots=False).summary  # reproducible from optimum.toml
    assert again["upper_stage"]["propellant_mass_fraction"] == pytest.approx(
        s["upper_stage"]["propellant_mass_fraction"], rel=1e-12)
    assert len((out / "optimization_history.csv").read_text().splitlines()) == res.evaluations + 1


@needs_ipopt
def test_ipopt_from_near_the_optimum_converges_and_passes_the_strict_checks(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = optimize(_near_optimum("ipopt"), tmp_path / "out", verbose=False)
    _check_optimum(res, tmp_path / "out")
    assert 1 <= res.iterations <= 8 and res.summary["optimization"]["algorithm"] == "IPOPT"
    assert "EXIT: Optimal Solution Found" in (tmp_path / "out" / "IPOPT.out").read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_converged_optimizer_whose_optimum_fails_the_checks_is_not_a_success(tmp_path, monkeypatch):
    """SLSQP converges from near the optimum; the re-run of its optimum is made to land 1 m
    past the runway (as a model whose re-run differs from the optimizer's evaluation would):
    the run must say it did not converge, naming the check."""
    import tsto_mdo.drivers.run_case as run_case_module
    real = run_case_module.run_case

    def one_metre_long(config, out=None, **kw):
        result = real(config, out, **kw)
        result.summary["return"]["downrange_at_landing_km"] = 1e-3
        return result
    monkeypatch.setattr(run_case_module, "run_case", one_metre_long)
    res = optimize(_near_optimum("scipy"), tmp_path / "out", verbose=False)
    assert res.iterations is not None and res.iterations <= 5  # SLSQP itself reports convergence
    assert not res.success
    assert res.message == "did not converge: the optimum fails downrange at landing [km] <= 0"
    assert res.summary["optimization"]["message"] == res.message and "Not a success" in res.report


WHOLE_RUNS = {
    "scipy SLSQP": ('library = "scipy"\n', None),
    "ipopt": ('library = "ipopt"\n', "cyipopt"),
    "pyoptsparse SLSQP": ('library = "pyoptsparse"\nalgorithm = "SLSQP"\n', "pyoptsparse"),
    "pyoptsparse IPOPT": ('library = "pyoptsparse"\nalgorithm = "IPOPT"\n', "pyoptsparse"),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", WHOLE_RUNS)
def test_every_installed_driver_reaches_the_baseline_optimum(tmp_path, monkeypatch, name):
    """The whole optimisation of optimize_baseline from its own start with each installed
    driver (bench_optimize.py: 17-22 iterations each), to SciPy SLSQP's optimum within 1e-5
    of PMF and passing the strict checks."""
    body, module = WHOLE_RUNS[name]
    for needed in (module, "cyipopt" if "IPOPT" in name else None):
        if needed and not _has(needed):
            pytest.skip(f"{needed} not installed")
    monkeypatch.chdir(tmp_path)
    res = optimize(_case(tmp_path, "[optimize]\n" + body), tmp_path / "out", verbose=False)
    _check_optimum(res, tmp_path / "out", abs_pmf=1e-5)
    assert res.iterations is not None and res.iterations < 30


@pytest.mark.parametrize("key,name,text,count", [
    ("ipopt:IPOPT", "IPOPT.out", "Number of Iterations....: 7\n\n  (scaled) ...\nEXIT: Optimal Solution Found.\n", 7),
    ("pyoptsparse:SLSQP", "SLSQP.out", "     ITER =    1     OBJ =  0.3E-01\n     ITER =    2     OBJ =  0.7E-01\n"
                                       "        NUMBER OF FUNC-CALLS:  NFUNC =   6\n", 2),
    ("pyoptsparse:CONMIN", "CONMIN.out", "     NUMBER OF ITERATIONS =   28\n\n     OBJECTIVE FUNCTION WAS "
                                         "EVALUATED           64  TIMES\n", 28),
    ("pyoptsparse:PSQP", "PSQP.out", " NIT=   2  NFV=   6  NFG=   3  F=0.125000\n EXIT FROM PSQP :\n"
                                     " NIT=   3  NFV=   6  NFG=   3  F=0.125000      ITERM=-10\n", 3),
])
def test_iterations_are_the_optimizers_own_count(tmp_path, key, name, text, count):
    """Excerpts of each optimizer's output file (toy runs of pyOptSparse 2.15.1 / IPOPT 3.14):
    the iteration count is the optimizer's, not the number of objective calls."""
    from tsto_mdo.drivers.optimizers import ALGORITHMS, OptimizerChoice
    (tmp_path / name).write_text(text)
    assert OptimizerChoice(ALGORITHMS[key]).iterations_from_output(tmp_path) == count
    assert OptimizerChoice(ALGORITHMS[key]).iterations_from_output(tmp_path / "none") is None
