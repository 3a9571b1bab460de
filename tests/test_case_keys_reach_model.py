"""Every key a user can set changes the model, or is on an explicit list.

For each leaf key of the case schema (walked from the dataclasses of tsto_mdo.case on the
baseline, wing panels and steering steps included), the baseline is re-run with that one
key perturbed, and some figure of the run summary must change (or the run must fail where
the baseline does not: the key then reached the model too). A key that is validated and
then ignored fails this test; a key refused with a CaseError naming it (e.g. a VSPAERO mesh
key while the back end is AVL) passes. The only keys spared are listed below, with reasons.
"""
from __future__ import annotations

import math
import typing
from pathlib import Path

import numpy as np
import pytest

from tsto_mdo.case import CaseConfig, CaseError, load_case, with_overrides
from tsto_mdo.drivers.run_case import run_case
from tsto_mdo.names import case_leaves

BASELINE = Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"

# Keys that do not enter the mission model, each with why:
NOT_MODEL_INPUTS = {
    # informational: names and descriptions, echoed in the summary and the reports
    "case.name": "label only", "case.description": "label only",
    "mission.launch_site.name": "label only",
    # the vortex-lattice back end choice: OpenVSP is optional; its own tests compare it with AVL
    "aero.backend": "back-end choice, tests/test_aero_subsonic.py and the VSPAERO tests",
    # whether `tsto run` writes cases.sql: an output switch, not a model input
    "solver.record": "output switch (tests/test_mission.py checks the recorder)",
    # the lattice's reference span and chord (AVL Bref / Cref, VSPAERO bref / cref) scale only
    # its moment coefficients, which the model does not use: lift and drag are on the
    # reference area (first_stage.reference.area_m2, walked here); VSPAERO's Reynolds number
    # on c_ref only feeds its own CDo, not used either (tsto_mdo/aero/vspaero.py)
    "first_stage.reference.span_m": "moment reference only (AVL Bref), no force coefficient uses it",
    "first_stage.reference.chord_m": "moment reference only (AVL Cref), no force coefficient uses it",
    # the settings of `tsto uq` (the sample it draws), not of the model: tests/test_uq*.py
    **{f"uncertainty.{k}": "`tsto uq` setting (tsto_mdo.uq), tests/test_uq.py"
       for k in ("method", "samples", "seed", "confidence_level")},
}
# Not walked: the keys of list entries the baseline does not have. It has no
# [[first_stage.surfaces]] (tails, canards, further fins) and no [[first_stage.fairings]], so
# their keys (role, chords, span, sweep, cant, count, ..., length_m, wetted_area_m2, ...) are
# never perturbed here; tests/test_airframe.py, test_lattice_surfaces.py and test_drag_buildup.py
# cover them.
# Whole sections that configure a driver, not the model: their keys are read by
# tsto_mdo.drivers.optimize / doe and tested in tests/test_optimize*.py / test_doe.py.
DRIVER_SECTIONS = ("optimize.", "doe.")

# Keys whose effect needs another key set first (a switch that is off in the baseline)
CONTEXT = {
    "trajectory.reverse_takeoff.": {"trajectory.reverse_takeoff.enabled": True},
    "trajectory.air_launch.": {"trajectory.air_launch.enabled": True},
    # the heat-flux tracking phase: at 90 kW/m2 the baseline's re-entry never reaches it
    "trajectory.reentry.heat_flux_gain_per_s": {"trajectory.reentry.reference_heat_flux_kW_m2": 300.0},
    # a self-steering upper stage flies no alpha steps (the baseline's two are refused with it)
    "upper_stage.guidance": {"upper_stage.steering": []},
    # the mission-level solver exists only when the model is closed by one
    "solver.mission_loop.max_iterations": {"solver.size_to_orbit": True},
    "solver.mission_loop.rtol": {"solver.size_to_orbit": True},
}
# Keys whose perturbed value is only valid with another key changed with it: twin fins
# (count 2) cannot both stand on the centreline uncanted (the lattice refuses coincident fins)
COUPLED = {"first_stage.vertical_tail.count": {"first_stage.vertical_tail.lateral_position_m": 1.0}}
# Perturbations the generic rule (x 1.1, or the other choice) would not make meaningful
PERTURB = {
    # a loose tolerance stops the balance's Newton after one step (its first step cuts the
    # baseline's residual to 0.0100 of the start, and the 1e-3 kg absolute tolerance ends the next)
    "solver.mission_loop.rtol": 0.05,
    "solver.mission_loop.max_iterations": 1,
    "solver.mass_loop.rtol": 1e-3,  # the mass loop stops earlier
    "solver.mass_loop.max_iterations": 2,
    "trajectory.rtol": 1e-5,
    "first_stage.tanks.fuel_density_kg_m3": 780.0,  # 0 = built-in table (RP-1 810 kg/m3)
    "first_stage.tanks.oxidizer_density_kg_m3": 1400.0,
    "upper_stage.tanks.fuel_density_kg_m3": 780.0,
    "upper_stage.tanks.oxidizer_density_kg_m3": 1400.0,
    "upper_stage.diameter_m": 2.2,  # 0 = the fuselage diameter (2.4 m)
    "first_stage.vertical_tail.root_te_to_base_m": 0.3,
    "trajectory.boostback.reserve_fraction": 0.02,
    "trajectory.ascent.pullup_delay_s": 5.0,
    "trajectory.ascent.pullup_extra_aoa_deg": 2.0,
    "limits.max_heat_flux_kW_m2": 500.0, "limits.max_dynamic_pressure_kPa": 30.0,
    "limits.max_load_factor": 8.0, "limits.runway_length_m": 3000.0,
    "mission.orbit_inclination_deg": 90.0,
    "upper_stage.steering[0].end_flight_path_angle_deg": 30.0,
    "upper_stage.steering[1].end_flight_path_angle_deg": 0.0,
    "trajectory.reentry.wall_temperature_ratio": 0.3,
    "mission.launch_site.elevation_m": 300.0,
    "trajectory.air_launch.flight_path_angle_deg": 10.0,
    # bounds only matter where they bind: make them bind (the run then fails: the key reached the model)
    "upper_stage.steering[1].duration_s": 100.0,  # 400 s outlasts burn 1
    # the floor moves the reported coast-floor margin (min coast altitude - floor) and, where
    # it binds, the optimal guidance's flight
    "upper_stage.coast_floor_altitude_km": 500.0,
    **{f"trajectory.time_caps.{k}_s": 5.0 for k in
       ("takeoff", "ascent", "coast", "reentry", "turn", "glideback", "landing")},
    # the friction cut-off Reynolds number binds only for a rough surface (production sheet metal)
    "aero.surface_roughness_m": 4.05e-5,
    # body spanwise vortices are shared over the plate's 4 sections: 5 rounds to the same 1 each
    "aero.vlm_body_spanwise": 8,
    "aero.mach_subsonic": (0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 0.95),
    "aero.mach_supersonic": (1.1, 1.3, 1.6, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0, 20.0),
}


_leaves = case_leaves  # (key path, value, field metadata, type) of every leaf key


def _perturbed(path, value, meta, typ):
    if path in PERTURB:
        return PERTURB[path]
    if isinstance(value, bool):
        return not value
    literal = [a for a in typing.get_args(typ) if typing.get_origin(a) is typing.Literal] or (
        [typ] if typing.get_origin(typ) is typing.Literal else [])
    if literal and isinstance(value, str):
        others = [c for c in typing.get_args(literal[0]) if c != value]
        return others[0] if others else None
    if isinstance(value, (int, float)):
        lo, hi = meta.get("lo"), meta.get("hi")
        if isinstance(value, int):
            return value + 1 if hi is None or value + 1 <= hi else value - 1
        new = value * 1.1 if value != 0 else 0.1 * (hi if hi is not None else 1.0)
        if hi is not None and new > hi:
            new = value * 0.9
        if lo is not None and new < lo:
            new = lo
        return new
    return None


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flat(v, key))
        elif isinstance(v, list):
            for i, item in enumerate(v):
                out.update(_flat(item, f"{key}[{i}]") if isinstance(item, dict) else {f"{key}[{i}]": item})
        else:
            out[key] = v
    return out


def _figures(config: CaseConfig) -> dict:
    """The run summary (timings and the case name left out) and every model output."""
    res = run_case(config, None, plots=False)
    flat = _flat(res.summary)
    figures = {k: v for k, v in flat.items() if not k.startswith("timing_s") and k != "case"}
    for name, meta in res.problem.model.list_outputs(val=True, out_stream=None):
        figures[f"output:{name}"] = tuple(np.ravel(meta["val"]).tolist()) + (np.shape(meta["val"]),)
    return figures


def _differs(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return True
    for k, va in a.items():
        vb = b[k]
        if isinstance(va, float) and isinstance(vb, float):
            if not (va == vb or (math.isnan(va) and math.isnan(vb))):
                return True
        elif va != vb:
            return True
    return False


def _schema_keys():
    config = load_case(BASELINE)
    return [(p, v, m, t) for p, v, m, t in _leaves(config)
            if p not in NOT_MODEL_INPUTS and not p.startswith(DRIVER_SECTIONS)]


def test_the_spared_keys_exist():
    """The lists above name real keys: a renamed key cannot hide here."""
    paths = {p for p, *_ in _leaves(load_case(BASELINE))}
    assert set(NOT_MODEL_INPUTS) <= paths
    assert set(PERTURB) <= paths
    assert set(COUPLED) | {k for extra in COUPLED.values() for k in extra} <= paths
    assert all(any(p.startswith(s) for p in paths) for s in DRIVER_SECTIONS)


@pytest.mark.slow  # ~135 s: re-runs the baseline once per case key (make test-slow)
def test_every_case_key_changes_the_model():
    base_config = load_case(BASELINE)
    reference = {}
    ignored = []
    for path, value, meta, typ in _schema_keys():
        new = _perturbed(path, value, meta, typ)
        if new is None:  # a single-choice literal (e.g. fuel = "RP-1"): nothing to perturb
            continue
        context = next((ctx for prefix, ctx in CONTEXT.items()
                        if path.startswith(prefix) and path not in ctx), {})
        key = repr(sorted(context.items()))
        if key not in reference:
            reference[key] = _figures(with_overrides(base_config, context))
        try:
            changed = with_overrides(base_config, {**context, **COUPLED.get(path, {}), path: new})
        except CaseError as exc:  # refused with a clear error: the other alternative
            assert path in str(exc), (path, str(exc))
            continue
        perturbed = _figures(changed)
        if not _differs(reference[key], perturbed):
            ignored.append(f"{path}: {value!r} -> {new!r}")
    assert not ignored, "case keys that change no model output:\n" + "\n".join(ignored)
