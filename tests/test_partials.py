"""Partials checks of the components whose partials the other tests leave out:
the aerodynamics (finite differences, checked against central differences at two other
steps that agree), and the declared sparsity of the vehicle components;
OpenAeroStruct's ``run_test`` pattern (tests/partials.py): check_partials plus an assertion."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import openmdao.api as om

from tsto_mdo.case import load_case
from tsto_mdo.components.aero import TABLE_SETTINGS, Aerodynamics
from tsto_mdo.components.planform import PlanformComp
from partials import reference_partials
from partials_check import check_partials_declared

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"


def test_aerodynamics_partials():
    c = load_case(BASELINE)
    # a coarse grid keeps the check small (each column is a table build)
    grid = {"alpha_min_deg": 0.0, "alpha_max_deg": 20.0, "alpha_step_deg": 5.0,
            "mach_subsonic": (0.3, 0.9), "mach_supersonic": (1.5, 5.0, 20.0)}
    prob = om.Problem(reports=False)
    settings = {name: getattr(c.aero, name) for name, _kw in TABLE_SETTINGS}  # the baseline's [aero]
    prob.model.add_subsystem("aero", Aerodynamics(**{**settings, **grid}), promotes=["*"])
    prob.setup(force_alloc_complex=False)
    prob.set_val("first_stage:fuselage:wing_root_te_to_base", 0.4, units="m")  # a placed wing: the offset has a partial
    # inside the domain of the inputs bounded below by 0 (a central difference at the bound
    # steps outside it, where the model holds the bound: half the one-sided slope): a blunt
    # fin base (Surface base_thickness_to_chord, case range 0-0.3), nozzle exits of 0.5 m^2
    # (inside the 4.5 m^2 base) and a 5 cm nose cap, so that the base drag, the plume relief
    # and the bluntness drag have partials
    prob.set_val("first_stage:vertical_tail:base_thickness_to_chord", 0.02)
    prob.set_val("first_stage:exit_area", 0.5, units="m**2")
    prob.set_val("first_stage:fuselage:nose_radius", 0.05, units="m")
    prob.run_model()
    # minimum_step: the fin's trailing edge stays at the base (0), where a relative step is
    # the minimum step, here the component's own 1e-5 scale rather than OpenMDAO's 1e-12.
    # Reference: central differences at relative steps 1e-4 and 1e-5, which must agree
    # (converged: measured within 2.2e-5 of each pair's largest entry)
    data = reference_partials(prob, prob.model.aero, method="fd", steps=(1e-4, 1e-5), minimum_step=1e-5,
                              dense=True)  # every output w.r.t. every input, by differences
    checked = 0
    for (of, wrt), v in data.items():  # declared pairs only (not: alpha of max L/D, a grid argmax)
        fwd = np.asarray(v["J_fwd"])
        wide, fd = v["J_fd"]
        scale = max(np.abs(fd).max(), 1e-8)
        assert np.abs(wide - fd).max() <= 5e-4 * scale + 1e-7, (of, wrt, "reference not converged")
        # the declared forward differences (1e-6) against the finer reference: within its
        # truncation error (measured: 3.8e-5 of the pair's largest entry)
        assert np.abs(fwd - fd).max() <= 5e-4 * scale + 1e-7, (of, wrt, np.abs(fwd - fd).max(), scale)
        checked += int(np.abs(fd).max() > 1e-6)
    assert checked >= 20  # the tables do depend on the geometry


def test_planform_partials_complex_step_vs_fd():
    prob = om.Problem(reports=False)
    comp = prob.model.add_subsystem("p", PlanformComp(n_panels=2), promotes=["*"])
    prob.setup(force_alloc_complex=True)
    prob.set_val("first_stage:wing:panels:root_chord", [6.0, 3.0], units="m")
    prob.set_val("first_stage:wing:panels:tip_chord", [3.0, 1.0], units="m")
    prob.set_val("first_stage:wing:panels:span", [6.0, 8.0], units="m")
    prob.set_val("first_stage:wing:panels:le_sweep", [60.0, 40.0], units="deg")
    prob.run_model()
    data = check_partials_declared(prob, comp, method="fd", form="central", step=1e-7, out_stream=None)
    from openmdao.utils.assert_utils import assert_check_partials
    assert_check_partials(data, atol=1e-5, rtol=1e-5)


# ----------------------------------------------------------------- declared sparsity
import pytest  # noqa: E402

from tsto_mdo.components.geometry import GeometryComp  # noqa: E402
from tsto_mdo.components.mass import FirstStageMass, UpperStageMass  # noqa: E402
from tsto_mdo.groups.vehicle import build_vehicle_problem  # noqa: E402

CASES = BASELINE.parent
# the baseline (series, one panel), the parallel layout (an upper-stage diameter of its own)
# and the two-panel cranked wing: three designs, so a pair zero at one by coincidence shows;
# the F-4 (its own fuselage length, a boat-tail) and the Orbiter (its own length): the
# geometry's branches of an existing airframe
SPARSITY_CASES = ("baseline.toml", "parallel_fuselage.toml", "alternative_wing.toml",
                  "validation/f4_phantom.toml", "validation/shuttle_orbiter.toml")
SPARSITY_COMPONENTS = {"planform": lambda c: PlanformComp(n_panels=len(c.first_stage.wing.panels)),
                       "geometry": lambda c: GeometryComp(**GeometryComp.case_options(c)),
                       "upper_stage_mass": lambda c: UpperStageMass(**UpperStageMass.case_options(c)),
                       "mass_loop.first_stage_mass": lambda c: FirstStageMass(**FirstStageMass.case_options(c))}


def _full_cs_jacobian(comp, h=1e-40):
    """Every (output, input) block of ``comp`` by complex step of its ``compute``, one input
    entry at a time (h = 1e-40: the imaginary part cannot cancel or round into the real)."""
    inp = {n: np.asarray(comp._inputs[n], dtype=complex).copy() for n in comp._var_rel_names["input"]}
    jac = {}
    for wrt, val in inp.items():
        for j in range(val.size):
            x = {k: v.copy() for k, v in inp.items()}
            x[wrt].flat[j] += 1j * h
            out = {}
            comp.compute(x, out)
            for of in comp._var_rel_names["output"]:
                col = np.atleast_1d(np.imag(np.asarray(out[of], dtype=complex))) / h
                jac.setdefault((of, wrt), np.zeros((col.size, val.size)))[:, j] = col
    return jac


def _declared_mask(comp, of, wrt, shape):
    info = comp._subjacs_info.get((f"{comp.pathname}.{of}", f"{comp.pathname}.{wrt}"))
    mask = np.zeros(shape, dtype=bool)
    if info is not None:
        if info["rows"] is None:
            mask[:] = True
        else:
            mask[info["rows"], info["cols"]] = True
    return mask


@pytest.mark.parametrize("case", SPARSITY_CASES)
@pytest.mark.parametrize("path", list(SPARSITY_COMPONENTS))
def test_declared_partials_cover_the_full_jacobian(case, path):
    """At a converged design, each component's full dense complex-step Jacobian is exactly
    zero outside its declared pattern; its check_partials (complex step against central
    differences) passes and reports no declared pair that is zero, except the branch pairs
    the component names (tank sphere/cylinder, parallel bay)."""
    config = load_case(CASES / case)
    vehicle = build_vehicle_problem(config)
    vehicle.run_model()
    values = {n: np.asarray(v).copy() for n, v in vehicle.model._get_subsystem(path)._inputs.items()}
    prob = om.Problem(reports=False)
    comp = prob.model.add_subsystem("c", SPARSITY_COMPONENTS[path](config), promotes=["*"])
    prob.setup(force_alloc_complex=True)
    for name, val in values.items():
        prob.set_val(name, val)
    prob.run_model()
    full = _full_cs_jacobian(comp)
    declared = 0
    for (of, wrt), jac in full.items():
        mask = _declared_mask(comp, of, wrt, jac.shape)
        declared += int(mask.any())
        assert np.all(jac[~mask] == 0.0), (case, of, wrt, jac[~mask])
    assert declared < len(full)  # the pattern is sparse
    # minimum_step: an input at 0 (the tail's trailing edge at the base) takes the step as
    # absolute; OpenMDAO's own minimum (1e-12) is a roundoff-sized step there
    data = check_partials_declared(prob, comp, method="fd", form="central", step=1e-6, step_calc="rel_avg",
                                   minimum_step=1e-6, out_stream=None, compact_print=True)
    for (of, wrt), v in data["c"].items():
        mask = _declared_mask(comp, of, wrt, full[of, wrt].shape)
        if not mask.any():
            continue
        cs = np.asarray(v["J_fwd"])  # OpenMDAO's complex step of the declared entries
        ref = full[of, wrt]
        assert np.allclose(cs[mask], ref[mask], rtol=1e-10, atol=1e-300), (case, of, wrt)
        fd = np.asarray(v["J_fd"])
        scale = max(np.abs(ref).max(), 1e-12)
        assert np.abs(fd - ref).max() <= 1e-4 * scale + 1e-10, (case, of, wrt, np.abs(fd - ref).max(), scale)
