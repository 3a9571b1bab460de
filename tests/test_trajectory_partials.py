"""The finite-difference derivatives of the two trajectories, each against a converged
central difference: the reference at two step sizes, which must agree with each other
(truncation and noise below the tolerance), and the model's derivative against both.

* The upper stage, guidance "steps" (the baseline's): the component's declared central
  differences (absolute steps ~1e-5 of each input's scale, UpperStageTrajectory), alone in a
  Problem at the baseline Mission's inputs (tests/partials.py ``alone``).
* The first-stage flight: the Mission differences aerodynamics and trajectory as one block
  (``first_stage_flight.approx_totals(**FIRST_STAGE_APPROX)``, tsto_mdo/groups/mission.py);
  those semi-totals are the derivatives the closure and a gradient-based study get. The
  block is rebuilt here from the baseline Mission's two components (their options and
  inputs) with the same approx_totals. (The first-stage component's own declared
  differences are not used inside the Mission: a group's approx_totals replaces them.)

Guidance "optimal" (its sensitivities are the component's partials) is checked in
tests/test_component_partials.py.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om
import pytest

from partials import alone, central_difference, reference_partials
from tsto_mdo import names
from tsto_mdo.components.aero import Aerodynamics
from tsto_mdo.components.first_stage_trajectory import FirstStageTrajectoryComp
from tsto_mdo.components.upper_stage_trajectory import UpperStageTrajectory
from tsto_mdo.groups.mission import FIRST_STAGE_APPROX


def _output_scales(comp):
    return {n.rsplit(".", 1)[-1]: max(float(np.abs(m["val"]).max()), float(np.abs(m["ref"]).max()))
            for n, m in comp.list_outputs(val=True, scaling=True, out_stream=None)}


def test_upper_stage_trajectory_partials(baseline_mission):
    """Declared central differences against central differences of a relative 1.6e-4 and
    4e-5 of each input (16 m and 4 m of staging altitude, 0.05 and 0.013 kg of dry mass):
    the integration runs at rtol 1e-10, ~1e-9 relative noise in the outputs, so the finer
    reference carries ~1e-5 of noise and the wider ~1e-5 of truncation. A pair matters when
    a 1 % change of the input moves the output by >= 1e-4 of its scale; the others are
    physically zero (the orbit does not depend on the staging downrange, the apogee reached
    not on the masses) and both sides are noise. Measured: the references agree within
    4.2e-6, the declared partials within 2.7e-7 of the finer one (the coast's lowest
    altitude w.r.t. the staging flight-path angle); the bound, 1e-4 for both, is the
    truncation the component's steps are sized for (UpperStageTrajectory)."""
    prob, comp = alone(baseline_mission, UpperStageTrajectory)
    assert comp.options["guidance"] == "steps"
    data = reference_partials(prob, comp, method="fd", steps=(1.6e-4, 4e-5))
    scales = _output_scales(comp)
    matters = {}
    for (of, wrt), v in data.items():
        wide, fine = v["J_fd"]
        mag = float(np.abs(fine).max())
        x = max(float(np.abs(prob.get_val(wrt)).max()), 1e-300)
        if mag * x / scales[of] < 1e-2:
            continue
        assert np.abs(wide - fine).max() <= 1e-4 * mag, (of, wrt, "reference not converged", wide, fine)
        matters[of, wrt] = float(np.abs(v["J_fwd"] - fine).max()) / mag
    bad = {k: e for k, e in matters.items() if e > 1e-4}
    assert not bad, f"declared partials off by more than 1e-4: {bad}"
    # the constraint depends on every mass, the thrust and the staging state
    assert len({wrt for of, wrt in matters if of == "upper_stage:propellant_remaining"}) >= 10
    assert len(matters) >= 60


# ------------------------------------------------------------------- first-stage flight
# by their summary and case keys (tsto_mdo.names derives the variables' names)
BLOCK_OF = tuple(names.variable(k) for k in ("return.downrange_at_landing_km", "staging.velocity_m_s",
                                              "staging.altitude_km", "first_stage.delta_v_m_s.total"))
# block inputs: the flight's own (masses, thrust, staging angle) and the geometry (each a
# table build: the wing's span and sweep, the fuselage length)
BLOCK_WRT = tuple(names.variable(k) for k in (
    "first_stage.dry_mass_kg", "first_stage.propellant_mass_kg", "upper_stage.total_mass_kg",
    "first_stage.thrust_vac_kN", "trajectory.staging_flight_path_angle_deg",
    "first_stage.wing.panels[i].span_m", "first_stage.wing.panels[i].le_sweep_deg", "first_stage.fuselage_length_m"))
GEOMETRY = BLOCK_WRT[5:]


@pytest.fixture(scope="module")
def flight_block(baseline_mission):
    """The first-stage flight block as the Mission builds it (aero, then trajectory, promoted
    whole, approx_totals FIRST_STAGE_APPROX), its components copies of the baseline Mission's
    with their options, its inputs at the Mission's values; run."""
    prob = om.Problem(reports=False)
    block = prob.model.add_subsystem("first_stage_flight", om.Group(), promotes=["*"])
    sources = []
    for cls in (Aerodynamics, FirstStageTrajectoryComp):
        src = next(baseline_mission.model.system_iter(typ=cls, recurse=True))
        block.add_subsystem(src.name, cls(**dict(src.options.items())), promotes=["*"])
        sources.append(src)
    block.approx_totals(**FIRST_STAGE_APPROX)
    made = {n.rsplit(".", 1)[-1] for s in sources for n, _ in s.list_outputs(out_stream=None)}
    inputs = {name.rsplit(".", 1)[-1]: (np.array(meta["val"]), meta["units"]) for src in sources
              for name, meta in src.list_inputs(val=True, units=True, out_stream=None)}
    for name, (val, units) in inputs.items():  # one value per promoted input: the Mission's
        if name not in made:
            prob.model.set_input_defaults(name, val, units=units)
    prob.setup()
    prob.run_model()
    for of in BLOCK_OF:  # the block is the Mission's: the same flight
        assert prob.get_val(of)[0] == baseline_mission.get_val(of)[0], of
    return prob


def test_first_stage_flight_block_totals(flight_block):
    """The block's semi-totals (forward differences, relative step 3e-3: FIRST_STAGE_APPROX)
    against central differences of the block at relative steps 3e-3 and 1e-3 (the flight is
    smooth only down to ~1e-4 relative changes of its inputs, FIRST_STAGE_APPROX's noise
    study), for every pair where a 1 % change of the input moves the output by >= 1e-4 of
    its scale (the Tsiolkovsky delta-V does not depend on the staging angle or the geometry).

    Measured (baseline): w.r.t. the flight's own inputs (masses, thrust, staging angle) the
    references agree within 1.4e-3 and the semi-totals are within 1.4e-2 of the finer one
    (the staging altitude w.r.t. the staging angle: the forward difference's truncation).
    W.r.t. the geometry (each point a table build) the references agree within 1.6e-2 (at
    1e-2 against 3e-3 they differ by up to 3 %, across the table's kinks) and the semi-totals
    are within 3.5e-2 (the landing downrange w.r.t. the fuselage length)."""
    prob = flight_block
    jac = prob.compute_totals(of=list(BLOCK_OF), wrt=list(BLOCK_WRT))
    scales = _output_scales(next(prob.model.system_iter(typ=FirstStageTrajectoryComp, recurse=True)))
    checked = 0
    for wrt in BLOCK_WRT:
        converged, rel = (2e-2, 5e-2) if wrt in GEOMETRY else (3e-3, 2e-2)
        x = float(np.abs(prob.get_val(wrt)).max())  # relative steps 3e-3 and 1e-3 of it
        wide, fine = central_difference(prob, wrt, BLOCK_OF, 3e-3 * x), central_difference(prob, wrt, BLOCK_OF, 1e-3 * x)
        for k, of in enumerate(BLOCK_OF):
            if abs(fine[k]) * x / scales[of] < 1e-2:
                continue
            model = float(jac[of, wrt][0, 0])
            assert wide[k] == pytest.approx(fine[k], rel=converged), (of, wrt, "reference not converged")
            assert model == pytest.approx(fine[k], rel=rel), (of, wrt, model, fine[k], wide[k])
            checked += 1
    assert checked >= 25
