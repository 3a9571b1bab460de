"""The mass-loop report (tsto_mdo.groups.vehicle.mass_loop_convergence) checked against what
OpenMDAO itself reports: the iteration count its solver prints (iprint), and the residuals
``System.list_outputs(residuals=True)`` lists, on the baseline vehicle (cases/baseline.toml)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest

from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.groups.vehicle import Vehicle, mass_loop_convergence

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


def _problem(model, maxiter=None):
    prob = om.Problem(model=model, reports=False)
    prob.setup(check=False)
    loop = next(s for s in prob.model.system_iter(recurse=True) if s.name == "mass_loop")
    if maxiter is not None:  # stopped early on purpose: an unconverged loop, not an error
        loop.nonlinear_solver.options["maxiter"] = maxiter
        loop.nonlinear_solver.options["err_on_non_converge"] = False
    return prob, loop


@pytest.mark.parametrize("solver, printed", [("nlbgs", "NLBGS"), ("newton", "Newton")])
def test_the_iteration_count_is_the_one_openmdao_prints(solver, printed, capsys):
    config = with_overrides(load_case(BASELINE), {"solver.mass_loop.type": solver})
    prob, loop = _problem(Vehicle(config=config))
    loop.nonlinear_solver.options["iprint"] = 1
    capsys.readouterr()
    prob.run_model()
    said = re.findall(rf"{printed} Converged in (\d+) iterations", capsys.readouterr().out)
    report = mass_loop_convergence(prob)
    assert said and report["iterations"] == int(said[-1])
    assert report["residual_norm_rel"] < 1e-10  # solver.mass_loop.rtol of the baseline (docs/case_file.md)


def test_the_residual_is_the_loops_own_after_a_stopped_solve():
    """Stopped after k = 6, 7, 8 block Gauss-Seidel passes: the reported residual is the norm of
    the loop's residuals as OpenMDAO lists them, and falls by the same factor per pass (a
    fixed-point iteration near its solution contracts by its loop gain, below 1)."""
    config = load_case(BASELINE)
    norms = []
    for k in (6, 7, 8):
        prob, loop = _problem(Vehicle(config=config), maxiter=k)
        prob.run_model()
        report = mass_loop_convergence(prob)
        listed = loop.list_outputs(residuals=True, units=True, out_stream=None)
        own = np.sqrt(sum(float(np.sum(np.square(meta["resids"]))) for _, meta in listed))
        assert report["iterations"] == k
        assert report["residual_norm"] == pytest.approx(own, rel=1e-12)
        norms.append(report["residual_norm"])
    gains = norms[1] / norms[0], norms[2] / norms[1]
    assert 0.0 < gains[0] < 1.0 and gains[1] == pytest.approx(gains[0], rel=0.05)


def test_the_loop_is_found_under_a_vehicle_group_too():
    """path = "" with the loop at vehicle.mass_loop (as in VehicleAero and the Mission): the same
    count and residual as the Vehicle model alone (every solve starts from the same guess)."""
    config = load_case(BASELINE)
    alone, _ = _problem(Vehicle(config=config))
    alone.run_model()
    outer = om.Group()
    outer.add_subsystem("vehicle", Vehicle(config=config), promotes=["*"])
    nested, loop = _problem(outer)
    assert loop.pathname == "vehicle.mass_loop"
    nested.run_model()
    a, b = mass_loop_convergence(alone), mass_loop_convergence(nested)
    assert (a["solver"], a["iterations"]) == (b["solver"], b["iterations"])
    assert b["residual_norm"] == pytest.approx(a["residual_norm"], rel=1e-6, abs=1e-9)
