"""Aero tables (thesis section 2.4, 4.4.2-4.4.3): grid, sanity of every cell, symmetry,
uncertainty factors, and the parallel-fuselage effect on CD0 (section 5.2)."""
from pathlib import Path

import numpy as np
import pytest

from case_component import case_problem
from regression import regression
from tsto_mdo.aero.tables import build_aero_table_from_case
from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.components.geometry import GeometryComp
from tsto_mdo.physics.geometry import body_shape

CASES = Path(__file__).resolve().parents[1] / "cases"
# Table 4.1 thrusts (vacuum, all engines) used to size the engine bays
THRUST_VAC_N = {"first_stage": 531e3, "upper_stage": 39.8e3}


def body_from_config(config):
    prob = case_problem(config, GeometryComp(**GeometryComp.case_options(config)), "geo")
    prob.setup()
    for st, t in THRUST_VAC_N.items():
        prob.set_val(f"{st}:thrust_vac", t, units="N")
    prob.run_model()
    g = lambda k: float(prob.get_val(f"first_stage:fuselage:{k}")[0])  # noqa: E731
    return body_shape(g("length"), g("nose_length"), g("section_area"), g("section_perimeter"))


@pytest.fixture(scope="module")
def baseline():
    config = load_case(CASES / "baseline.toml")
    body = body_from_config(config)
    return config, body, build_aero_table_from_case(config, body)


def test_grid_covers_the_flight(baseline):
    _, _, t = baseline
    assert t.mach.max() >= 20.0 and t.mach.min() <= 0.1
    assert t.alpha_deg.min() <= -10.0 and t.alpha_deg.max() >= 45.0
    assert np.any(t.mach < 1) and np.any(t.mach > 1)
    assert np.all(np.diff(t.mach) > 0) and np.all(np.diff(t.alpha_deg) > 0)


def test_every_cell_finite_and_drag_positive(baseline):
    _, _, t = baseline
    assert np.all(np.isfinite(t.cl)) and np.all(np.isfinite(t.cd))
    assert np.all(t.cd > 0.0)
    # drag grows away from alpha = 0 in every row (lift-dependent drag >= 0)
    i0 = int(np.flatnonzero(t.alpha_deg == 0.0)[0])
    assert np.all(t.cd >= t.cd[:, [i0]] - 1e-12)


def test_lift_odd_about_zero_alpha(baseline):
    _, _, t = baseline  # flat (uncambered, untwisted) symmetric configuration
    pos = (t.alpha_deg > 0) & (t.alpha_deg <= 10)
    for a in t.alpha_deg[pos]:
        j, k = np.flatnonzero(t.alpha_deg == a)[0], np.flatnonzero(t.alpha_deg == -a)[0]
        assert np.allclose(t.cl[:, j] + t.cl[:, k], 0.0, atol=1e-3 * np.abs(t.cl[:, j]).max())
        assert np.allclose(t.cd[:, j], t.cd[:, k], rtol=1e-3)


def test_zero_lift_buildup_stored_and_consistent(baseline):
    _, _, t = baseline
    ex = t.extra
    i0 = int(np.flatnonzero(t.alpha_deg == 0.0)[0])
    assert np.allclose(ex["cd0"], t.cd[:, i0], rtol=1e-9)
    sup = t.mach > 1
    # one build-up on both sides of M 1: the parts sum to C_D0 everywhere
    assert np.allclose(ex["cd0"], ex["cd_friction"] + ex["cd_wave"] + ex["cd_base"] + ex["cd_bluntness"], rtol=1e-12)
    assert np.allclose(ex["cd0"], sum(ex["cd0_parts"].values()), rtol=1e-12)
    assert np.all(ex["cd_wave"][sup] > 0) and np.all(ex["cd_base"] > 0)
    # compressible friction falls with Mach, no longer held at its subsonic value
    assert np.all(np.diff(ex["cd_friction"][sup]) < 0)
    # supersonic CD0 falls with Mach from M 1.2 (thesis Fig. 2.24 trend)
    assert np.all(np.diff(ex["cd0"][t.mach >= 1.2]) <= 1e-12)


def test_base_drag_switch(baseline):
    config, body, t = baseline
    off = build_aero_table_from_case(with_overrides(config, {"aero.include_base_drag": False}), body)
    sup = t.mach > 1
    assert np.all(off.extra["cd_base"] == 0.0)
    assert np.allclose(off.extra["cd0"][sup], t.extra["cd0"][sup] - t.extra["cd_base"][sup])
    # the same switch governs the subsonic base drag (Hoerner): rows shift by exactly it
    assert np.all(t.extra["cd_base"][~sup] > 0)
    assert np.allclose(off.cd[~sup], t.cd[~sup] - t.extra["cd_base"][~sup][:, None])


@pytest.mark.parametrize("regime", ["subsonic", "supersonic"])
def test_uncertainty_factors_scale_cd0_and_cdi(baseline, regime):
    config, body, t = baseline
    f = with_overrides(config, {f"uncertainty.cd0_{regime}": 1.25, f"uncertainty.cdi_{regime}": 0.8})
    u = build_aero_table_from_case(f, body)
    rows = t.mach < 1 if regime == "subsonic" else t.mach > 1
    assert np.allclose(u.extra["cd0"][rows], 1.25 * t.extra["cd0"][rows], rtol=1e-12)
    assert np.allclose(u.extra["cd0"][~rows], t.extra["cd0"][~rows], rtol=1e-12)
    cdi_t = t.cd - t.extra["cd0"][:, None]
    cdi_u = u.cd - u.extra["cd0"][:, None]
    assert np.allclose(cdi_u[rows], 0.8 * cdi_t[rows], rtol=1e-9, atol=1e-12)
    assert np.allclose(u.cd[~rows], t.cd[~rows]) and np.allclose(u.cl, t.cl)


def test_parallel_fuselage_changes_supersonic_cd0_more(baseline):
    config, _, t = baseline
    path = CASES / "parallel_fuselage.toml"
    if path.exists():
        par = load_case(path)
    else:  # section 5.2 layout on the baseline (the case file belongs to the vehicle model)
        par = with_overrides(config, {"first_stage.fuselage.layout": "parallel",
                                      "first_stage.propellant_mass_kg": 22000.0,
                                      "upper_stage.propellant_mass_kg": 5000.0})
    assert par.first_stage.fuselage.layout == "parallel"
    p = build_aero_table_from_case(par, body_from_config(par))
    sub = (t.mach >= 0.3) & (t.mach <= 0.8)
    sup = (t.mach >= 1.2) & (t.mach <= 5.0)
    d_sub = np.abs(p.extra["cd0"][sub] - t.extra["cd0"][sub]).max()
    d_sup = np.abs(p.extra["cd0"][sup] - t.extra["cd0"][sup]).min()
    # the parallel fuselage changes supersonic CD0 more than subsonic CD0 (here:
    # the smallest supersonic change against the largest subsonic one)
    assert d_sup > d_sub


def test_aerodynamics_component_matches_builder_and_fd_partial(baseline):
    from tsto_mdo.components.aero import Aerodynamics
    config, body, t = baseline
    prob = case_problem(config, Aerodynamics(**Aerodynamics.case_options(config)), "aero")
    prob.setup()
    prob.set_val("first_stage:fuselage:length", body.length, units="m")
    prob.set_val("first_stage:fuselage:nose_length", body.nose_length, units="m")
    prob.set_val("first_stage:fuselage:section_area", body.base_area, units="m**2")
    prob.set_val("first_stage:fuselage:section_perimeter", np.pi * body.diameter, units="m")
    prob.run_model()
    assert np.allclose(prob.get_val("aero:CD"), t.cd, rtol=1e-6)
    assert np.allclose(prob.get_val("aero:CL"), t.cl, rtol=1e-6, atol=1e-9)
    alpha, ld = t.max_lift_to_drag()
    assert np.allclose(prob.get_val("aero:max_lift_to_drag"), ld, rtol=1e-6)
    assert prob.get_val("aero:max_lift_to_drag_subsonic")[0] == pytest.approx(ld[t.mach < 1].max(), rel=1e-6)
    # dS/d(span) of a trapezoid = mean chord
    span = "first_stage:wing:panels:span"
    J = prob.compute_totals(["aero:reference_area"], [span])
    assert J["aero:reference_area", span][0, 0] == pytest.approx(0.5 * (5.72 + 1.45), rel=1e-4)


def test_csv_round_trip(baseline, tmp_path):
    from tsto_mdo.reporting.aero_plots import write_aero_csv
    _, _, t = baseline
    paths = {p.stem: p for p in write_aero_csv(t, tmp_path)}
    cd = np.genfromtxt(paths["aero_cd"], delimiter=",", skip_header=1)
    assert np.allclose(cd[:, 0], t.mach) and np.allclose(cd[:, 1:], t.cd, rtol=1e-5)
    per_mach = np.genfromtxt(paths["aero_mach"], delimiter=",", names=True)
    alpha, ld = t.max_lift_to_drag()
    assert np.allclose(per_mach["max_ld"], ld, rtol=1e-5)
    assert np.allclose(per_mach["cd0"], t.extra["cd0"], rtol=1e-5)


def _fine_table(config, body, step):
    """The baseline table on a Mach grid of ``step`` from M 0.3 to 20, M 1 included (the gap
    between the two grids is then one step too)."""
    sub = tuple(np.round(np.arange(0.3, 0.99 + 1e-9, step), 6))
    sup = tuple(np.round(np.arange(1.0, 20.0 + 1e-9, step), 6))
    over = {"aero.mach_subsonic": sub, "aero.mach_supersonic": sup, "aero.alpha_step_deg": 5.0,
            "aero.alpha_min_deg": 0.0, "aero.alpha_max_deg": 40.0}
    return build_aero_table_from_case(with_overrides(config, over), body)


def test_every_column_is_continuous_in_mach(baseline):
    """No jump from M 0.3 to 20 in C_L, C_D (every alpha column, 0-40 deg) or C_D0: the largest
    step between neighbouring Mach numbers must halve when the grid step halves (0.02 -> 0.01;
    within 0.6x: a jump would keep its size). The steepest smooth change is the transonic
    bridge at 40 deg, where the linear lattice lift (no stall model) meets the supersonic
    shock-expansion lift: ~0.06 in C_L per 0.01 of Mach."""
    config, body, _ = baseline
    coarse, fine = _fine_table(config, body, 0.02), _fine_table(config, body, 0.01)
    for name in ("cl", "cd"):
        step_c = np.abs(np.diff(getattr(coarse, name), axis=0)).max(axis=0)
        step_f = np.abs(np.diff(getattr(fine, name), axis=0)).max(axis=0)
        assert np.all(step_f <= 0.6 * step_c + 1e-9), (name, step_f / np.maximum(step_c, 1e-300))
    cd0_c = np.abs(np.diff(coarse.extra["cd0"])).max()
    cd0_f = np.abs(np.diff(fine.extra["cd0"])).max()
    assert cd0_f <= 0.6 * cd0_c, (cd0_f, cd0_c)


def test_plume_relief_is_the_power_on_build_up(baseline):
    """The table's plume relief equals the build-up's power-off minus power-on C_D0 (Fleeman's
    rule changes the fuselage base alone), for the baseline's 1.005 m^2 of nozzle exits."""
    import dataclasses
    from tsto_mdo.aero.drag_buildup import zero_lift_drag
    from tsto_mdo.aero.geometry import aero_geometry_from_case
    from tsto_mdo.aero.reynolds import reference_reynolds_per_m
    from tsto_mdo.aero.tables import build_aero_table, plume_relief
    config, body, _ = baseline
    geom = dataclasses.replace(aero_geometry_from_case(config, body), nozzle_exit_area=1.005)
    m = np.array([0.3, 0.9, 1.5, 4.0])
    re = reference_reynolds_per_m(m, config.aero.reference_altitude_m)
    off = zero_lift_drag(geom, m, re)
    on = zero_lift_drag(geom, m, re, powered=True, nozzle_exit_area=1.005)
    np.testing.assert_allclose(plume_relief(geom, off.parts["base:fuselage"]), off.total - on.total,
                               rtol=1e-12, atol=1e-15)
    t = build_aero_table(geom, config.aero, config.uncertainty, use_cache=False)
    assert np.all(t.extra["cd_plume_relief"] > 0)


LATTICE_PROVENANCE = ("AVLBackend().polar of aero_geometry_from_case(cases/baseline.toml) at M 0.3, "
                      "fuselage 15.6 and 15.7 m, first pinned at commit d60a5a9 (2026-12-17)")


def test_the_lattice_depends_on_the_fuselage_length(monkeypatch):
    """Why a propellant-only step (it moves only the fuselage length) re-solves AVL: the
    lattice is not independent of the length. The fuselage plate runs from the nose to the
    base (chord = length - x_le), the wing is placed from the base
    (``wing_root_te_to_base``), so a longer body lengthens the plate ahead of the wing.
    Measured (baseline planform, 2.4 m body, 3.36 m nose): C_L_alpha at M 0.3 3.22296072 at
    15.6 m, 3.22261775 at 15.7 m (-1.06e-4 relative), smooth in the length (-3.4e-3 per m);
    AVL's output precision is far finer (15.6 m + 1e-6 m: all 9 digits equal). So the polar
    cache keys on the length, and a length change is a miss, not a reuse."""
    from tsto_mdo.aero.avl import AVLBackend
    from tsto_mdo.aero.geometry import aero_geometry_from_case
    monkeypatch.setenv("TSTO_AERO_CACHE", "off")
    config = load_case(CASES / "baseline.toml")
    polars = []
    for length in (15.6, 15.6 + 1e-6, 15.7):
        AVLBackend.clear_cache()
        geom = aero_geometry_from_case(config, body_shape(length, 3.36, 0.25 * np.pi * 2.4**2, np.pi * 2.4))
        polars.append(AVLBackend().polar(geom, np.array([0.3])))
    # regression values (AVL's lattice of the baseline; a change: the lattice, the mesh or
    # AVL moved); what the test needs is the last two lines, the dependence on the length
    assert polars[0].cl_alpha[0] == regression(3.22296072, rel=1e-8, provenance=LATTICE_PROVENANCE)
    assert polars[1].cl_alpha[0] == pytest.approx(polars[0].cl_alpha[0], rel=1e-8)
    assert polars[2].cl_alpha[0] / polars[0].cl_alpha[0] - 1.0 == regression(-1.064e-4, rel=0.01,
                                                                             provenance=LATTICE_PROVENANCE)
    assert polars[2].info["polar_cache"]["solved"] == 1
