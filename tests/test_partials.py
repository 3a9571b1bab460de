"""Partials checks of the components whose partials the other tests leave out (issue 14):
the aerodynamics (finite differences inside, checked against central differences of
another step), OpenAeroStruct's ``run_test`` pattern: check_partials plus an assertion."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import openmdao.api as om

from tsto_mdo.case import load_case
from tsto_mdo.components.aero import Aerodynamics
from tsto_mdo.components.planform import PlanformComp

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


def test_aerodynamics_partials():
    c = load_case(BASELINE)
    # a coarse grid keeps the check small (each column is a table build)
    aero = dataclasses.replace(c.aero, alpha_min_deg=0.0, alpha_max_deg=20.0, alpha_step_deg=5.0,
                               mach_subsonic=(0.3, 0.9), mach_supersonic=(1.5, 5.0, 20.0))
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("aero", Aerodynamics(config_aero=aero, uncertainty=c.uncertainty), promotes=["*"])
    prob.setup(force_alloc_complex=False)
    prob.set_val("first_stage:fuselage_wing_root_te_to_base", 0.4, units="m")  # a placed wing: the offset has a partial
    prob.run_model()
    data = prob.check_partials(method="fd", form="central", step=1e-5, step_calc="rel_avg",
                               out_stream=None, compact_print=True)
    d = data["aero"]
    checked = 0
    for (of, wrt), v in d.items():
        if "J_fwd" not in v:
            continue  # not declared: alpha of max L/D, the grid's discrete argmax
        fwd, fd = np.asarray(v["J_fwd"]), np.asarray(v["J_fd"])
        scale = max(np.abs(fd).max(), 1e-8)
        # forward (1e-6) against central (1e-5) differences: they agree to truncation error
        assert np.abs(fwd - fd).max() <= 2e-3 * scale + 1e-7, (of, wrt, np.abs(fwd - fd).max(), scale)
        checked += int(np.abs(fd).max() > 1e-6)
    assert checked >= 20  # the tables do depend on the geometry


def test_planform_partials_complex_step_vs_fd():
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("p", PlanformComp(n_panels=2), promotes=["*"])
    prob.setup(force_alloc_complex=True)
    prob.set_val("first_stage:wing:panels:root_chord", [6.0, 3.0], units="m")
    prob.set_val("first_stage:wing:panels:tip_chord", [3.0, 1.0], units="m")
    prob.set_val("first_stage:wing:panels:span", [6.0, 8.0], units="m")
    prob.set_val("first_stage:wing:panels:le_sweep", [60.0, 40.0], units="deg")
    prob.run_model()
    data = prob.check_partials(method="fd", form="central", step=1e-7, out_stream=None)
    from openmdao.utils.assert_utils import assert_check_partials
    assert_check_partials(data, atol=1e-5, rtol=1e-5)
