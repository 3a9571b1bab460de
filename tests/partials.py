"""OpenAeroStruct's ``run_test`` pattern for tsto-mdo's components: ``check_partials`` of one
component at one stated point, then ``assert_check_partials`` with stated tolerances.

The component is checked where the model put it (``comp`` inside ``prob``, e.g. a set-up
baseline Vehicle), so that its options and its input values are the model's own; or alone
in a Problem built from a component of a set-up model (:func:`alone`), its options and
inputs copied from it.

The reference depends on how the component computes its partials, read from its declared
partials (:func:`declared_methods`):

* analytic partials of a complex-safe component: complex step (exact to roundoff);
* analytic partials of a black box (CEA, a flight) and complex-step partials: central
  differences, at two step sizes (``steps``) that must agree with each other to
  ``converged_rtol`` (the reference is converged: truncation and noise are below it),
  and the component's partials must agree with both;
* finite-difference partials: as the previous, the reference at two steps distinct from
  the declared one.
"""
from __future__ import annotations

import warnings

import numpy as np
import openmdao.api as om
from openmdao.utils.assert_utils import assert_check_partials

from partials_check import check_partials_declared


def declared_methods(comp: om.ExplicitComponent) -> set[str]:
    """How ``comp`` computes the partials it declares: a subset of {"exact", "cs", "fd"}
    ("exact": ``compute_partials`` or a constant ``val``)."""
    return {meta.get("method", "exact") for meta in comp._declared_partials_patterns.values()}


def alone(prob: om.Problem, cls: type, force_alloc_complex: bool = False, options_from: om.Problem | None = None):
    """(problem, component): a copy of the first ``cls`` component of the set-up and run
    ``prob``, alone in a Problem at its inputs' values (with their units), run. Its options
    are those of the first ``cls`` component of ``options_from`` (a set-up model of
    another case, e.g. another guidance) if given, else the copied component's; an input
    the new component lacks or shapes otherwise is left at its default."""
    comp = next(prob.model.system_iter(typ=cls, recurse=True))
    source = comp if options_from is None else next(options_from.model.system_iter(typ=cls, recurse=True))
    new = cls(**dict(source.options.items()))
    values = [(name.rsplit(".", 1)[-1], np.array(meta["val"]), meta["units"])
              for name, meta in comp.list_inputs(val=True, units=True, out_stream=None)]
    p = om.Problem(reports=False)
    p.model.add_subsystem("c", new, promotes=["*"])
    p.setup(force_alloc_complex=force_alloc_complex)
    p.final_setup()
    shapes = {name.rsplit(".", 1)[-1]: np.shape(meta["val"])
              for name, meta in new.list_inputs(val=True, out_stream=None)}
    for name, val, units in values:
        if shapes.get(name) == val.shape:
            p.set_val(name, val, units=units)
    p.run_model()
    return p, new


def run_partials_test(prob: om.Problem, comp: om.ExplicitComponent, *, method: str, atol: float,
                      rtol: float, steps=None, step_calc: str = "rel_avg", converged_rtol: float | None = None,
                      converged_atol: float = 0.0, scaled_atol: float = 0.0, pairs=None,
                      minimum_step: float | None = None) -> dict:
    """``check_partials`` of ``comp`` (run at the current point of ``prob``) and
    ``assert_check_partials`` of its declared (of, wrt) pairs, or of ``pairs`` alone (a
    predicate on (of, wrt)), within ``atol + rtol |J_ref|`` elementwise.

    ``method`` "cs": complex step, ``steps`` ignored. ``method`` "fd": central differences
    at the two ``steps`` (``step_calc``, ``minimum_step``: as check_partials); the two
    references must agree within ``converged_atol + converged_rtol |J|``. ``scaled_atol``
    adds ``scaled_atol |y| / |x|`` to both absolute tolerances of a pair (|y|: the output's
    largest value or its ``ref``, |x|: the input's largest nonzero value): the error in the
    change of y that a change of x by its own size predicts, as a fraction of y, for a
    derivative that is near zero at the point. Returns {(of, wrt): check data} of the
    asserted pairs (relative names)."""
    if method == "fd" and converged_rtol is None:
        raise ValueError("method 'fd' needs converged_rtol (the two references' agreement)")
    data = reference_partials(prob, comp, method=method, steps=steps, step_calc=step_calc,
                              minimum_step=minimum_step)
    declared = {k: v for k, v in data.items() if pairs is None or pairs(*k)}
    assert declared, f"{comp.pathname}: no declared pair to check"
    scale = _pair_scales(comp) if scaled_atol else {}
    for key, v in declared.items():
        extra = scaled_atol * scale.get(key, 0.0)
        if method == "fd":
            wide, fine = v["J_fd"]
            np.testing.assert_allclose(wide, fine, rtol=converged_rtol, atol=converged_atol + extra,
                                       err_msg=f"{comp.pathname} {key}: reference not converged at steps {steps}")
        assert_check_partials({comp.pathname: {key: v}}, atol=atol + extra, rtol=rtol)
    return declared


def reference_partials(prob: om.Problem, comp: om.ExplicitComponent, *, method: str, steps=None,
                       step_calc: str = "rel_avg", minimum_step: float | None = None,
                       dense: bool = False) -> dict:
    """{(of, wrt): check_partials data} of the declared pairs of ``comp``: ``J_fwd`` its
    partials, ``J_fd`` the complex step (``method`` "cs") or the list of central
    differences at the two ``steps`` (``method`` "fd"). A declared pair that is zero at the
    point fails (tests/partials_check.py) unless ``dense``: the component declares every
    pair, by finite differences, without a sparsity to check."""
    kwargs = dict(method=method, includes=[comp.pathname], out_stream=None, compact_print=True)
    check = _check_dense if dense else check_partials_declared
    if method == "cs":
        data = _copied(check(prob, comp, **kwargs)[comp.pathname])
    else:
        if steps is None or len(steps) != 2:
            raise ValueError("method 'fd' needs two steps (the reference's convergence)")
        kwargs.update(form="central", step_calc=step_calc)
        if minimum_step is not None:
            kwargs["minimum_step"] = minimum_step
        # one check_partials per step, its arrays copied at once: OpenMDAO 3.45 returns the
        # component's own buffer as J_fd of a declared pair, overwritten by the next step
        # (given a list of steps, every step's J_fd is the last one's)
        runs = [_copied(check(prob, comp, step=h, **kwargs)[comp.pathname]) for h in steps]
        data = runs[0]
        for key, v in data.items():
            v["J_fd"] = [r[key]["J_fd"] for r in runs]
            v["steps"] = list(steps)
    return {k: v for k, v in data.items() if "J_fwd" in v}


def _check_dense(prob, comp, **kwargs):
    """``prob.check_partials(**kwargs)`` without OpenMDAO's warning on zero declared pairs
    (a component declaring every pair has them by design)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"(?s).*has zero derivatives", category=om.DerivativesWarning)
        return prob.check_partials(**kwargs)


def _copied(data: dict) -> dict:
    """check_partials data of one component with its Jacobians copied out of OpenMDAO's buffers."""
    return {key: {k: (np.array(x) if k in ("J_fd", "J_fwd") else x) for k, x in v.items()}
            for key, v in data.items()}


def _pair_scales(comp) -> dict:
    """(of, wrt) -> |y| / |x| (see run_partials_test), relative names."""
    ys = {n.rsplit(".", 1)[-1]: max(float(np.abs(m["val"]).max()), float(np.abs(m["ref"]).max()))
          for n, m in comp.list_outputs(val=True, scaling=True, out_stream=None)}
    xs = {n.rsplit(".", 1)[-1]: float(np.abs(m["val"]).max())
          for n, m in comp.list_inputs(val=True, out_stream=None)}
    return {(of, wrt): y / x for of, y in ys.items() for wrt, x in xs.items() if x > 0.0}


def worst_relative_error(checked: dict, floor: float = 0.0) -> float:
    """max over the pairs of |J - J_ref|_max / |J_ref|_max (pairs with |J_ref|_max <= floor
    left out): the figure a docstring quotes as measured."""
    worst = 0.0
    for v in checked.values():
        refs = v["J_fd"] if isinstance(v["J_fd"], list) else [v["J_fd"]]
        for ref in refs:
            mag = float(np.abs(ref).max())
            if mag > floor:
                worst = max(worst, float(np.abs(np.asarray(v["J_fwd"]) - ref).max()) / mag)
    return worst


def central_difference(prob: om.Problem, wrt: str, of, h: float) -> np.ndarray:
    """Central difference of the outputs ``of`` (their first entries) w.r.t. input ``wrt`` of
    a set-up, run ``prob`` at the absolute step ``h``; ``wrt`` is set back and the model run
    there again, so the problem is left at its point."""
    x0 = prob.get_val(wrt).copy()
    runs = []
    for sign in (1.0, -1.0):
        prob.set_val(wrt, x0 + sign * h)
        prob.run_model()
        runs.append(np.array([prob.get_val(o)[0] for o in of]))
    prob.set_val(wrt, x0)
    prob.run_model()
    return (runs[0] - runs[1]) / (2.0 * h)
