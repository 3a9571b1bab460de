"""The compiled first-stage flight (trajectory/flight_kernel.py) against SciPy's RK45.

``simulate_first_stage(inp, integrator="scipy")`` integrates the same compiled right-hand
side and event functions with ``scipy.integrate.solve_ivp``: only the integrator, its step
control and the event location differ, so the two flights agree to the integration error.
(Before the kernel, that SciPy path reproduced the pure-Python flight of commit 8d90240
bit for bit at its rtol of 1e-7: same right-hand-side count, same samples; the side-by-side
benchmark compares against that code itself.)
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest

from tsto_mdo.case import load_case
from tsto_mdo.groups.vehicle import first_stage_inputs_from_case
from tsto_mdo.trajectory import first_stage as fs
from tsto_mdo.trajectory import flight_kernel as kern
from tsto_mdo.trajectory.first_stage import simulate_first_stage

CASES = Path(__file__).resolve().parents[1] / "cases"
# extremes taken over the recorded samples (the accepted steps), not located as events
SAMPLED_PEAKS = {"peak_heat_flux_kW_m2", "max_dynamic_pressure_kPa", "max_load_factor",
                 "min_reentry_altitude_km", "reentry_floor_margin_km", "altitude_after_reentry_km"}


def _with(inp, **reentry):
    st = inp.settings
    return dataclasses.replace(inp, settings=dataclasses.replace(
        st, reentry=dataclasses.replace(st.reentry, **reentry)))


@pytest.fixture(scope="module")
def baseline():
    return first_stage_inputs_from_case(load_case(CASES / "baseline.toml"))


@pytest.fixture(scope="module")
def scenarios(baseline):
    """Every segment kind: the baseline (take-off, ascent, gamma hold, staging, coast,
    re-entry, turn, glide, flare, landing run), reverse take-off, boostback, heat-flux
    tracking, a load-limited dive below the runway (virtual terrain, the turn's dive-bottom
    watch event) and a pull-up delay (time and off-floor events)."""
    st = baseline.settings
    return {
        "baseline": baseline,
        "reverse_takeoff": first_stage_inputs_from_case(load_case(CASES / "reverse_takeoff.toml")),
        "boostback_4pct": first_stage_inputs_from_case(load_case(CASES / "boostback_4pct.toml")),
        "heat_track_300": _with(baseline, reference_heat_flux_kW_m2=300.0),
        "load_limit_2_6g": _with(baseline, max_load_factor=2.6),
        "pullup_delay": dataclasses.replace(baseline, settings=dataclasses.replace(
            st, ascent=dataclasses.replace(st.ascent, pullup_delay_s=5.0, pullup_extra_aoa_deg=2.0))),
    }


@pytest.mark.parametrize("name", ["baseline", "reverse_takeoff", "boostback_4pct",
                                  "heat_track_300", "load_limit_2_6g", "pullup_delay"])
def test_compiled_flight_matches_scipy_rk45(scenarios, name):
    inp = scenarios[name]
    new = simulate_first_stage(inp)
    ref = simulate_first_stage(inp, integrator="scipy")
    assert new.history.segments == ref.history.segments
    assert abs(new.ret["downrange_at_landing_km"] - ref.ret["downrange_at_landing_km"]) * 1e3 < 0.1
    assert new.staging.velocity == pytest.approx(ref.staging.velocity, rel=1e-6)
    # the same steps, up to the rounding of the error estimate (measured within 4 %)
    assert new.n_rhs == pytest.approx(ref.n_rhs, rel=0.08)
    for key, v in ref.ret.items():  # every summary figure (to 1 m, 1 kW/m2, 1e-3 g)
        if isinstance(v, bool):
            assert new.ret[key] is v
        else:  # peaks over the samples move with the step placement: measured 1.4e-4
            rel = 2e-3 if key in SAMPLED_PEAKS else 1e-5
            assert new.ret[key] == pytest.approx(v, rel=rel, abs=1e-3), key
    for k, v in ref.delta_v.as_dict().items():
        assert getattr(new.delta_v, k) == pytest.approx(v, rel=1e-6, abs=1e-4), k


def test_failing_flight_fails_the_same_way(baseline):
    """3000 kg of propellant: staging but no pull-out, the same segment and time."""
    inp = dataclasses.replace(baseline, propellant_mass=3000.0)
    msgs = []
    for integrator in ("compiled", "scipy"):
        with pytest.raises(om.AnalysisError, match="hits the ground") as err:
            simulate_first_stage(inp, integrator=integrator)
        msgs.append(str(err.value))
    assert msgs[0] == msgs[1]


def test_history_samples_are_the_accepted_steps(baseline):
    """The recorded quantities are those of the state at each sample (as the old record())."""
    res = simulate_first_stage(baseline)
    h = res.history
    assert h.time.size > 500 and np.all(np.diff(h.time) >= 0.0)
    f = fs._Flight(baseline)
    i = int(np.argmax(h.segment == "glideback")) + 5
    y = np.zeros(fs.N_STATE)
    y[fs.IH], y[fs.IV], y[fs.IG], y[fs.IM] = h.altitude[i], h.velocity[i], h.gamma[i], h.mass[i]
    f._guide("max_ld", False, 0.0, False, 0.0, 0.0, False)
    out = kern.record(f.ctx, np.zeros(1), y[None, :].copy(), 1)[0]
    assert out == pytest.approx([h.alpha[i], h.mach[i], h.dynamic_pressure[i], h.load_factor[i],
                                 h.heat_flux[i], h.thrust[i]], rel=1e-12)


def test_altitude_out_of_the_atmosphere_is_an_analysis_error(baseline):
    f = fs._Flight(baseline)
    y = np.zeros(fs.N_STATE)
    y[fs.IH], y[fs.IV], y[fs.IM] = 1.2e6, 100.0, 1e4
    with pytest.raises(om.AnalysisError, match="1200.0 km left the atmosphere model range"):
        f.probe((kern.EV_MACH, 0, 2.5), 0.0, y)


def test_cache_key_follows_the_compiled_in_sources():
    """numba keys a cached function on its own file only: every cached entry closes over a
    digest of the atmosphere, gravity, heating and loss sources compiled into it, and the
    functions they call are not cached on their own."""
    for entry in (kern.fly_segment, kern.event_value, kern.aero_coefficients, kern.record,
                  kern.rhs_value):
        cells = [c.cell_contents for c in entry.py_func.__closure__]
        assert kern._dependency_digest() in cells
    for inner in (kern.rhs, kern.forces, kern.event_at, kern.integrate):
        assert not inner.targetoptions.get("cache")


def test_an_interrupt_inside_a_compiled_kernel_stops_as_an_interrupt():
    """numba's dispatcher turns a SIGINT whose handler raised during the kernel into a
    SystemError caused by the KeyboardInterrupt (seen in `tsto optimize` under Ctrl-C):
    call_compiled re-raises the interrupt; any other SystemError passes unchanged."""
    from tsto_mdo.trajectory.flight_kernel import call_compiled

    def interrupted_kernel():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("CPUDispatcher(fly_segment) returned a result with an exception set") from exc

    def broken_kernel():
        raise SystemError("a real fault")

    with pytest.raises(KeyboardInterrupt):
        call_compiled(interrupted_kernel)
    with pytest.raises(SystemError, match="a real fault"):
        call_compiled(broken_kernel)
    assert call_compiled(lambda a, b: a + b, 2, 3) == 5
