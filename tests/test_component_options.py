"""Configuration enters the components through declared options and inputs only (visible
in the N2, as in OpenAeroStruct and OpenConcept): no component of tsto_mdo.components holds
the case config or a section of it; and the aero geometry has one builder, so the case's
path (tsto_mdo.aero.geometry.aero_geometry_from_case, the studies' and tests' tables) and
the model's (the Aerodynamics component, the table `tsto aero` writes) agree to the bit;
numbers the components read from the case before are inputs that reach the model."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest

from tsto_mdo import case as case_module, names
from tsto_mdo.aero.geometry import aero_geometry_from_case
from tsto_mdo.aero.tables import build_aero_table
from tsto_mdo.case import load_case
from tsto_mdo.components.first_stage_trajectory import SWEPT, TRAJECTORY_SETTINGS, FirstStageTrajectoryComp
from tsto_mdo.drivers.aero_tables import aero_for_case
from tsto_mdo.groups.mission import build_mission_problem
from tsto_mdo.groups.vehicle import vehicle_and_aero_table, vehicle_body_shape

CASES = Path(__file__).resolve().parents[1] / "cases"


def _holds_case(value) -> bool:
    """Whether an option value is (or contains) the case config or one of its sections."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return type(value).__module__ == case_module.__name__
    if isinstance(value, (tuple, list, set)):
        return any(_holds_case(v) for v in value)
    if isinstance(value, dict):
        return any(_holds_case(v) for v in value.values())
    return False


def _project_class(comp) -> str | None:
    """The tsto_mdo.components class a model component is (or derives from; the mission's
    timing mixins of components.discipline apart), None if none."""
    for cls in type(comp).__mro__:
        if cls.__module__.startswith("tsto_mdo.components.") and cls.__module__ != "tsto_mdo.components.discipline":
            return cls.__name__
    return None


@pytest.mark.parametrize("name", ["baseline", "validation/f4_phantom"])
def test_no_component_holds_the_case(name):
    """Every component of the set-up mission (the baseline; the F-4 with its tails, surfaces
    and fairings) is inspected option by option."""
    prob = build_mission_problem(load_case(CASES / f"{name}.toml"))
    holding, seen = set(), set()
    for comp in prob.model.system_iter(recurse=True, typ=om.ExplicitComponent):
        cls = _project_class(comp)
        if cls is None:
            continue
        seen.add(cls)
        holding |= {(cls, key) for key, value in comp.options.items() if _holds_case(value)}
    assert {"GeometryComp", "UpperStageMass", "FirstStageMass", "Aerodynamics", "FirstStageTrajectoryComp",
            "UpperStageTrajectory"} <= seen
    assert holding == set()


@pytest.mark.parametrize("name", ["baseline", "reverse_takeoff", "boostback_2pct", "validation/f4_phantom",
                                  "maddock_validation"])
def test_the_trajectory_settings_round_trip(name):
    """The first-stage trajectory's options (its case_options) and its four swept inputs at the
    case's values give back the case's Trajectory section exactly, every key of every
    sub-table: none is dropped or defaulted on the way (the reverse take-off, boostback and
    air-launch cases set sub-table keys away from the schema's defaults)."""
    config = load_case(CASES / f"{name}.toml")
    comp = FirstStageTrajectoryComp(**FirstStageTrajectoryComp.case_options(config))
    inputs = {names.variable("trajectory." + path): np.array([names.case_value(config.trajectory, path)])
              for path in SWEPT}
    assert comp.trajectory_settings(inputs) == config.trajectory
    if name not in ("baseline", "validation/f4_phantom"):
        assert config.trajectory != case_module.Trajectory()  # a round trip of non-default values


def test_the_trajectory_options_cover_the_schema():
    """Every [trajectory] leaf key (tsto_mdo.names.case_leaves) is an option named by its path
    (sub-table dot as '_') with the schema's default, or one of the four inputs; none both."""
    leaves = {path: default for path, default, _m, _h in names.case_leaves(case_module.Trajectory())}
    options = {path: (name, kw["default"]) for name, path, kw in TRAJECTORY_SETTINGS}
    assert set(options) | set(SWEPT) == set(leaves) and not set(options) & set(SWEPT)
    assert all(name == path.replace(".", "_") and default == leaves[path]
               for path, (name, default) in options.items())
    comp = FirstStageTrajectoryComp()
    assert comp.options["reentry_reference_heat_flux_kW_m2"] == 90.0  # Reentry's default
    with pytest.raises(ValueError, match="reentry_max_aoa_deg"):  # the schema's range: 5 to 60 deg
        FirstStageTrajectoryComp(reentry_max_aoa_deg=70.0)


def test_the_inspection_finds_a_case_section():
    """The check itself: a section, a tuple of them and the config are found; numbers,
    strings and tuples of them are not."""
    config = load_case(CASES / "baseline.toml")
    assert _holds_case(config) and _holds_case(config.aero) and _holds_case((1.0, config.first_stage.engine))
    assert not any(_holds_case(v) for v in (1.0, "avl", (0.1, 0.2), ("vertical_fin",), np.ones(3)))


@pytest.fixture(scope="module")
def baseline_model():
    config = load_case(CASES / "baseline.toml")
    prob, table = vehicle_and_aero_table(config)
    return config, prob, table


def test_one_builder_case_and_model_geometry_agree(baseline_model):
    """The case's AeroGeometry (case values, the case's wing rule on its own planform) and
    the component's (the model's inputs, the geometry component's wing placement) are one
    object: same fingerprint, every field (fuselage body and nozzle exits from the model)."""
    config, prob, _table = baseline_model
    aero = prob.model.aero
    model = aero._geometry(aero._inputs)
    exits = float(prob.get_val("first_stage:exit_area", units="m**2")[0])
    assert exits > 0.0  # the plume relief is part of the comparison
    case = aero_geometry_from_case(config, vehicle_body_shape(prob), nozzle_exit_area=exits)
    assert case.fingerprint() == model.fingerprint()


def test_one_builder_tables_identical(baseline_model):
    """`tsto aero`'s table of the baseline (tsto_mdo.drivers.aero_tables.aero_for_case, the
    model's component) and a table built afresh (no cache) from the case's geometry are
    equal element by element: lift, drag, zero-lift drag and plume relief."""
    config, prob, _table = baseline_model
    tsto_aero, _summary, _report = aero_for_case(config)
    exits = float(prob.get_val("first_stage:exit_area", units="m**2")[0])
    geom = aero_geometry_from_case(config, vehicle_body_shape(prob), nozzle_exit_area=exits)
    fresh = build_aero_table(geom, config.aero, config.uncertainty, use_cache=False)
    np.testing.assert_array_equal(fresh.cl, tsto_aero.cl)
    np.testing.assert_array_equal(fresh.cd, tsto_aero.cd)
    np.testing.assert_array_equal(fresh.extra["cd0"], tsto_aero.extra["cd0"])
    np.testing.assert_array_equal(fresh.extra["cd_plume_relief"], tsto_aero.extra["cd_plume_relief"])
    assert np.any(fresh.extra["cd_plume_relief"] > 0.0)  # not a comparison of zeros


def test_former_case_reads_are_inputs_that_reach_the_model():
    """Numbers the components read from the case config before are inputs now: set on a
    built vehicle problem (no rebuild), they change its outputs as their equations say.
    Eq. 2.16: l_nose = (l_nose/D) D_eq (baseline: series, D_eq = the 2.4 m fuselage);
    Eq. 2.31: both quarter-chord points are placed from the fuselage base, so moving the
    tail's root trailing edge 0.5 m forward shortens l_v by exactly 0.5 m."""
    from tsto_mdo.groups.vehicle import build_vehicle_problem
    prob = build_vehicle_problem(load_case(CASES / "baseline.toml"))
    prob.run_model()
    arm0 = float(prob.get_val("first_stage:vertical_tail:arm", units="m")[0])
    prob.set_val("first_stage:fuselage:nose_length_to_diameter", 2.0)
    prob.set_val("first_stage:vertical_tail:root_te_to_base", 0.5, units="m")
    prob.run_model()
    d_eq = float(prob.get_val("first_stage:fuselage:equivalent_diameter", units="m")[0])
    assert d_eq == pytest.approx(2.4, rel=1e-12)
    assert prob.get_val("first_stage:fuselage:nose_length", units="m")[0] == pytest.approx(2.0 * d_eq, rel=1e-12)
    assert prob.get_val("first_stage:vertical_tail:arm", units="m")[0] == pytest.approx(arm0 - 0.5, abs=1e-9)


def test_rudder_ratio_input_scales_the_tail_mass():
    """Eq. 2.31 (Roskam's GD method, W_v = 0.19 (... (1 + S_r/S_v)^0.217 ...)^1.014): at a fixed
    take-off mass, S_r/S_v from 0.2 to 0.5 multiplies the tail mass by (1.5/1.2)^(0.217 x 1.014)."""
    from case_component import case_problem

    from tsto_mdo.components.mass import FirstStageMass
    config = load_case(CASES / "baseline.toml")
    prob = case_problem(config, FirstStageMass(**FirstStageMass.case_options(config)))
    prob.setup()
    for name, value in (("vehicle:takeoff_mass", 43000.0), ("first_stage:vertical_tail:area", 3.85),
                        ("first_stage:vertical_tail:aspect_ratio", 1.26), ("first_stage:vertical_tail:taper_ratio", 0.4),
                        ("first_stage:vertical_tail:arm", 1.35)):
        prob.set_val(name, value)
    tail = []
    for ratio in (0.2, 0.5):
        prob.set_val("first_stage:vertical_tail:rudder_to_tail_area", ratio)
        prob.run_model()
        tail.append(float(prob.get_val("first_stage:mass_breakdown:vertical_tail", units="kg")[0]))
    assert tail[1] / tail[0] == pytest.approx((1.5 / 1.2) ** (0.217 * 1.014), rel=1e-12)
