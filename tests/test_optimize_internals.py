"""What the optimizer drivers rely on in OpenMDAO, checked by behaviour.

tsto_mdo/optimizer_drivers.py uses OpenMDAO's public API and the hooks of its driver template,
plus any private member listed in OPENMDAO_PRIVATE with the reason (none). Each test here fails
if a new OpenMDAO changes what the drivers count on (not merely a name), before an
optimisation silently misbehaves; pyproject.toml therefore pins no upper version."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import openmdao
import openmdao.api as om
import pytest
from openmdao.core.driver import Driver

from tsto_mdo import optimizer_drivers
from tsto_mdo.optimizer_drivers import OPENMDAO_PRIVATE, BackoffScipyOptimizeDriver

ROOT = Path(__file__).resolve().parents[1]
# the hooks OpenMDAO's driver template (openmdao/utils/scaffolding_templates/Driver_template)
# tells a driver writer to override
TEMPLATE_HOOKS = {"_declare_options", "_setup_driver", "_setup_comm", "_get_name"}


def test_openmdao_pin_has_no_upper_bound_and_is_met():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    pin = next(d for d in deps if d.startswith("openmdao"))
    lo = re.fullmatch(r"openmdao>=([\d.]+)", pin).group(1)
    version = tuple(int(p) for p in openmdao.__version__.split(".")[:2])
    assert version >= tuple(int(p) for p in lo.split(".")[:2])


def test_no_private_openmdao_member_beyond_the_list():
    """Every ``._name`` of the drivers' source that OpenMDAO's Driver, Problem or Group
    defines is a template hook or listed, with its reason, in OPENMDAO_PRIVATE."""
    source = Path(optimizer_drivers.__file__).read_text()
    openmdao_names = set().union(*(dir(obj) for obj in (Driver(), Driver().supports, om.Problem(reports=False),
                                                        om.Group())))
    used = set(re.findall(r"\.(_[a-z]\w*)", source)) & openmdao_names
    listed = {name for cls, name, why in OPENMDAO_PRIVATE if why}
    assert used - TEMPLATE_HOOKS == listed


class _Counted(om.ExplicitComponent):
    """f = (x - 3)^2 + y^2, g = x + y, runs counted; AnalysisError for x > 9."""

    def initialize(self):
        self.runs = 0

    def setup(self):
        self.add_input("x", 0.0, units="m")
        self.add_input("y", np.zeros(3))
        self.add_output("f", 0.0)
        self.add_output("g", 0.0)
        self.declare_partials("*", "*", method="fd")

    def compute(self, inputs, outputs):
        self.runs += 1
        if inputs["x"][0] > 9.0:
            raise om.AnalysisError("x past 9 m")
        outputs["f"] = (inputs["x"][0] - 3.0) ** 2 + inputs["y"][1] ** 2
        outputs["g"] = inputs["x"][0] + inputs["y"][1]


def _problem(driver=None):
    prob = om.Problem(reports=False)
    comp = prob.model.add_subsystem("c", _Counted(), promotes=["*"])
    # in km over [ref0, ref] (a unit other than the model's, and an offset), and one entry of y
    prob.model.add_design_var("x", lower=-0.01, upper=0.01, ref0=-0.01, ref=0.01, units="km")
    prob.model.add_design_var("y", indices=[1], lower=-5.0, upper=5.0, ref=2.0)
    prob.model.add_objective("f", ref=2.0)
    prob.model.add_constraint("g", lower=4.0, ref=10.0)
    prob.driver = driver or BackoffScipyOptimizeDriver(optimizer="SLSQP", disp=False)
    prob.setup()
    prob.final_setup()
    return prob, comp


def test_design_variables_go_in_with_openmdaos_own_scaling():
    """x driver-scaled -> model (Problem.set_val with the documented scaled = (value + adder) x
    scaler in the design variable's units): OpenMDAO's get_design_var_values gives x back."""
    prob, _ = _problem()
    d = prob.driver
    d._set_x(np.array([0.75, 1.5]))
    assert prob.get_val("x", units="m")[0] == pytest.approx(5.0)  # 0.75 of the way over [-10, 10] m
    assert prob.get_val("y")[1] == pytest.approx(3.0) and prob.get_val("y")[0] == 0.0
    back = d.get_design_var_values(driver_scaling=True)
    assert back["x"][0] == pytest.approx(0.75) and back["y"][0] == pytest.approx(1.5)
    lb, ub = d._bounds("design_var")  # Driver.autoscaler's scaled bounds
    assert lb == pytest.approx([0.0, -2.5]) and ub == pytest.approx([1.0, 2.5])
    cl, cu = d._bounds("constraint")
    assert cl == pytest.approx([0.4]) and cu == pytest.approx([optimizer_drivers.INF])


def test_the_model_run_runs_the_model_once_and_passes_failures_on():
    """One model run per call (System.run_solve_nonlinear), counted in the public
    driver.result.model_evals (DriverResult.track_stats); the model's AnalysisError reaches
    the caller as it is."""
    prob, comp = _problem()
    d = prob.driver
    runs, evals = comp.runs, d.result.model_evals
    d._set_x(np.array([0.5, 0.0]))
    d._run_model()
    assert (comp.runs - runs, d.result.model_evals - evals) == (1, 1)
    assert d.get_objective_values()["f"][0] == pytest.approx(9.0 / 2.0)  # x = 0 m: (0 - 3)^2 / ref 2
    d._set_x(np.array([0.99, 0.0]))  # x = 9.8 m
    with pytest.raises(om.AnalysisError, match="x past 9 m"):
        d._run_model()


def test_totals_are_driver_scaled_at_the_models_point():
    """Problem.compute_totals(driver_scaling=True) at the point the driver set."""
    prob, _ = _problem()
    d = prob.driver
    assert d._evaluate(np.array([0.75, 1.5])) is not None  # x = 5 m, y[1] = 3
    jac = d._derivatives(np.array([0.75, 1.5]))
    # df/dx_scaled = 2 (x - 3) x 20 m / ref 2; df/dy_scaled = 2 y x ref 2 / 2; dg: 20 / 10, 2 / 10
    assert jac == pytest.approx(np.array([[40.0, 6.0], [2.0, 0.2]]), rel=1e-5)


def test_each_evaluation_is_recorded_once(tmp_path):
    """Each evaluation is one driver case (RecordingDebugging), a failed one included."""
    prob, _ = _problem()
    prob.driver.add_recorder(om.SqliteRecorder(str(tmp_path / "r.sql")))
    prob.setup()
    prob.set_val("x", -10.0, units="m")
    evaluations = []
    prob.driver.on_evaluation = lambda failed=None: evaluations.append(failed)
    prob.run_driver()
    prob.cleanup()
    cases = om.CaseReader(str(tmp_path / "r.sql")).list_cases("driver", out_stream=None)
    assert len(cases) == len(evaluations) >= 3 and len(set(cases)) == len(cases)
    assert prob.get_val("x", units="m")[0] == pytest.approx(3.5, abs=1e-4)  # min on x + y >= 4
