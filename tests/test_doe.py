"""DOE sweeps: plan and factor mapping, MPI = serial, resume without loss or duplicates, failures."""
from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from tsto_mdo.case import load_case, with_overrides
from tsto_mdo.drivers.doe import run_doe
from tsto_mdo.drivers.doe_plan import DoeError, make_plan, resolve_case
from tsto_mdo.drivers.doe_records import read_records

from mpi_available import mpi_missing

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / "cases" / "baseline.toml"


def _write(tmp_path: Path, name: str, doe: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'extends = "{BASELINE.as_posix()}"\n[case]\nname = "{name}"\n' + doe)
    return path


# 8 cases: 2 staging angles x 2 aspect-ratio factors x 2 upper-stage propellant masses;
# all model inputs, so one problem serves every case.
EIGHT = """
[doe]
generator = "full_factorial"
[[doe.factors]]
name = "trajectory.staging_flight_path_angle_deg"
levels = 2
lower = 77
upper = 80
[[doe.factors]]
name = "wing.aspect_ratio_factor"
values = [1.0, 1.1]
[[doe.factors]]
name = "upper_stage.propellant_mass_kg"
values = [5900.0, 6000.0]
"""


def _outputs(result):
    """case id -> (status, tuple of finite outputs) for comparisons."""
    out = {}
    for cid, rec in result.records.items():
        out[cid] = (rec.success, {k: v for k, v in rec.outputs.items() if math.isfinite(v)})
    return out


def test_plan_and_derived_planform_factors(tmp_path):
    """Full factorial of 2 x 2 x 2; AR x f keeps S and sweep, S x f keeps AR (span/chord scaling)."""
    cfg = load_case(_write(tmp_path, "eight", EIGHT))
    plan = make_plan(cfg)
    assert len(plan) == 8 and len({p.case_id for p in plan}) == 8
    assert make_plan(cfg)[3].case_id == plan[3].case_id  # stable ids
    p0 = cfg.first_stage.wing.panels[0]
    case = next(p for p in plan if p.factors["wing.aspect_ratio_factor"] == 1.1)
    r = resolve_case(cfg, case)
    span, cr, ct = (r.inputs[k][0] for k in (f"first_stage.wing.panels[i].{k}" for k in ("span_m", "root_chord_m", "tip_chord_m")))
    area0 = p0.span_m * (p0.root_chord_m + p0.tip_chord_m) / 2
    area = span * (cr + ct) / 2
    assert area == pytest.approx(area0, rel=1e-12)
    assert (span**2 / area) / (p0.span_m**2 / area0) == pytest.approx(1.1, rel=1e-12)
    assert r.full_config.first_stage.wing.panels[0].le_sweep_deg == p0.le_sweep_deg
    s_cfg = load_case(_write(tmp_path, "area", '[doe]\ngenerator = "list"\n[[doe.factors]]\nname = "wing.area_factor"\n'
                                                 '[[doe.cases]]\nvalues = [1.2]\n'))
    r = resolve_case(s_cfg, make_plan(s_cfg)[0])
    span, cr, ct = (r.inputs[k][0] for k in (f"first_stage.wing.panels[i].{k}" for k in ("span_m", "root_chord_m", "tip_chord_m")))
    assert span * (cr + ct) / 2 == pytest.approx(1.2 * area0, rel=1e-12)
    assert span**2 / (span * (cr + ct) / 2) == pytest.approx(p0.span_m**2 / area0, rel=1e-12)


def test_structural_factor_rebuilds_and_input_factor_matches_rebuild(tmp_path):
    """An option (launch elevation) makes its own structure group; an input set by the driver
    gives exactly what a problem built from the overridden case gives."""
    import openmdao.api as om
    from tsto_mdo.groups.mission import build_mission_problem
    path = _write(tmp_path, "mixed", """
[doe]
generator = "list"
[[doe.factors]]
name = "mission.launch_site.elevation_m"
[[doe.factors]]
name = "first_stage.wing.panels[0].le_sweep_deg"
[[doe.cases]]
values = [0.0, 45.0]
[[doe.cases]]
values = [0.0, 50.0]
[[doe.cases]]
values = [800.0, 45.0]
""")
    cfg = load_case(path)
    resolved = [resolve_case(cfg, p) for p in make_plan(cfg)]
    assert resolved[0].structure_key == resolved[1].structure_key != resolved[2].structure_key
    assert resolved[2].structure_config.mission.launch_site.elevation_m == 800.0
    result = run_doe(cfg, tmp_path / "out", progress=False, plots=False)
    rec = result.records[resolved[1].planned.case_id]
    prob = build_mission_problem(with_overrides(load_case(BASELINE), {"first_stage.wing.panels[0].le_sweep_deg": 50.0}))
    try:
        prob.run_model()
    except om.AnalysisError:
        pass
    ours = rec.outputs["staging.velocity_m_s"]
    assert ours == pytest.approx(float(prob.get_val("staging:velocity")[0]), rel=1e-10)


def test_failing_case_recorded_with_message_others_complete(tmp_path):
    """A case whose first stage cannot finish its ascent (propellant for ~2 s of burn) fails
    with its reason recorded; the other cases of the sweep complete."""
    path = _write(tmp_path, "fail", """
[doe]
generator = "list"
[[doe.factors]]
name = "first_stage.propellant_mass_kg"
[[doe.cases]]
label = "nominal"
values = [30000.0]
[[doe.cases]]
label = "starved"
values = [400.0]
[[doe.cases]]
label = "nominal+"
values = [30500.0]
""")
    result = run_doe(path, tmp_path / "out", progress=False, plots=False)
    rows = {r["label"]: r for r in result.rows()}
    assert rows["starved"]["status"] == "failed"
    assert "AnalysisError" in rows["starved"]["message"] and len(rows["starved"]["message"]) > 30
    for label in ("nominal", "nominal+"):
        assert rows[label]["status"] in ("ok", "failed")
        assert math.isfinite(rows[label]["staging.velocity_m_s"])  # the first stage flew
    assert rows["nominal+"]["staging.velocity_m_s"] > rows["nominal"]["staging.velocity_m_s"]
    # the CSV has the failure and its message
    text = result.csv_path.read_text()
    assert "starved" in text and "failed" in text and "AnalysisError" in text
    # a bad factor value is reported with the loader's range message, not recorded
    bad = _write(tmp_path, "bad", '[doe]\ngenerator = "list"\n[[doe.factors]]\nname = "trajectory.staging_flight_path_angle_deg"\n'
                                  '[[doe.cases]]\nvalues = [95.0]\n')
    r = run_doe(bad, tmp_path / "bad_out", progress=False, plots=False)
    row = r.rows()[0]
    assert row["status"] == "failed" and "outside the allowed range" in row["message"]
    assert not r.records


def test_bad_doe_tables_are_clear_errors(tmp_path):
    with pytest.raises(DoeError, match="lower < upper"):
        make_plan(load_case(_write(tmp_path, "a", '[doe]\n[[doe.factors]]\nname = "first_stage.propellant_mass_kg"\n'
                                                  'levels = 3\nlower = 5\nupper = 5\n')))
    with pytest.raises(DoeError, match="categorical"):
        make_plan(load_case(_write(tmp_path, "b", '[doe]\ngenerator = "latin_hypercube"\n[[doe.factors]]\n'
                                                  'name = "case_file"\nvalues = ["x.toml"]\n')))
    with pytest.raises(DoeError, match="did you mean"):
        run_doe(load_case(_write(tmp_path, "c", '[doe]\noutputs = ["staging.velocity_ms"]\n[[doe.factors]]\n'
                                                 'name = "first_stage.propellant_mass_kg"\nvalues = [3e4]\n')),
                tmp_path / "c", progress=False)


def test_latin_hypercube_plan_is_reproducible(tmp_path):
    pytest.importorskip("pydoe", reason="OpenMDAO's LatinHypercubeGenerator imports `pydoe`")
    path = _write(tmp_path, "lhs", '[doe]\ngenerator = "latin_hypercube"\nsamples = 6\nseed = 3\n'
                                   '[[doe.factors]]\nname = "trajectory.staging_flight_path_angle_deg"\nlower = 70\nupper = 80\n'
                                   '[[doe.factors]]\nname = "first_stage.propellant_mass_kg"\nlower = 28000\nupper = 32000\n')
    a, b = make_plan(load_case(path)), make_plan(load_case(path))
    assert [p.case_id for p in a] == [p.case_id for p in b] and len(a) == 6
    x = sorted(p.factors["trajectory.staging_flight_path_angle_deg"] for p in a)
    # one sample per stratum of width 10/6 deg
    assert all(70 + i * 10 / 6 <= v <= 70 + (i + 1) * 10 / 6 for i, v in enumerate(x))


def test_resume_records_each_case_once_and_equals_uninterrupted(tmp_path):
    """A sweep stopped after 3 cases and re-run records each case once; the union equals an
    uninterrupted run (same ids, same values to 1e-12)."""
    path = _write(tmp_path, "eight", EIGHT)
    part = run_doe(path, tmp_path / "resumed", progress=False, plots=False, limit=3)
    assert len(part.records) == 3 and part.n_missing == 5
    rest = run_doe(path, tmp_path / "resumed", progress=False, plots=False)
    assert rest.ran == 5 and len(rest.records) == 8 and rest.n_missing == 0
    again = run_doe(path, tmp_path / "resumed", progress=False, plots=False)
    assert again.ran == 0  # nothing left to run
    # exactly one record per case over all SQLite files
    count = {}
    records = tmp_path / "resumed" / "records"
    for side in records.glob("*.json"):
        meta = json.loads(side.read_text())
        con = sqlite3.connect(records / meta["files"][0])
        n = con.execute("SELECT COUNT(*) FROM driver_iterations").fetchone()[0]
        con.close()
        for cid in meta["ids"][:n]:
            count[cid] = count.get(cid, 0) + 1
    assert sorted(count.values()) == [1] * 8
    full = run_doe(path, tmp_path / "full", progress=False, plots=False)
    a, b = _outputs(rest), _outputs(full)
    assert a.keys() == b.keys()
    for cid in a:
        assert a[cid][0] == b[cid][0]
        assert a[cid][1].keys() == b[cid][1].keys()
        for k, v in a[cid][1].items():
            assert v == pytest.approx(b[cid][1][k], rel=1e-12, abs=1e-12), (cid, k)


def test_interrupted_case_is_not_recorded(tmp_path, monkeypatch):
    """Ctrl-C inside a case: earlier cases stay recorded, the interrupted one is not (OpenMDAO
    would record it with the previous case's success flag), and a re-run finishes the sweep."""
    from tsto_mdo.groups import mission as mission_mod
    path = _write(tmp_path, "eight", EIGHT)
    calls = {"n": 0}
    original = mission_mod.Mission._solve_nonlinear if hasattr(mission_mod.Mission, "_solve_nonlinear") else None
    import openmdao.api as om

    def interrupting(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return om.Group._solve_nonlinear(self, *a, **k)

    monkeypatch.setattr(mission_mod.Mission, "_solve_nonlinear", interrupting)
    with pytest.raises(KeyboardInterrupt, match="re-run the same command"):
        run_doe(path, tmp_path / "out", progress=False, plots=False)
    monkeypatch.undo()
    assert original is None or mission_mod.Mission._solve_nonlinear is original
    recorded = read_records(tmp_path / "out" / "records")
    assert len(recorded) == 2
    final = run_doe(path, tmp_path / "out", progress=False, plots=False)
    assert final.ran == 6 and len(final.records) == 8


@pytest.mark.skipif(mpi_missing() is not None, reason=str(mpi_missing()))
def test_mpi_two_processes_equal_serial(tmp_path):
    """8 cases on 2 MPI ranks (round-robin, one SQLite file per rank) = the serial run to 1e-10."""
    path = _write(tmp_path, "eight", EIGHT)
    par = run_doe(path, tmp_path / "mpi", procs=2, progress=False, plots=False)
    ser = run_doe(path, tmp_path / "serial", progress=False, plots=False)
    files = {rec.source for rec in par.records.values()}
    assert len(files) == 2  # both ranks recorded cases
    a, b = _outputs(par), _outputs(ser)
    assert a.keys() == b.keys() and len(a) == 8
    for cid in a:
        assert a[cid][0] == b[cid][0]
        assert a[cid][1].keys() == b[cid][1].keys()
        for k, v in a[cid][1].items():
            assert v == pytest.approx(b[cid][1][k], rel=1e-10, abs=1e-12), (cid, k)


def test_csv_and_plots(tmp_path):
    """results.csv has a row per case with factors, status and outputs; a two-factor sweep gets
    a plot per factor and a contour map per output."""
    import csv
    path = _write(tmp_path, "two", """
[doe]
generator = "full_factorial"
outputs = ["staging.velocity_m_s", "return.downrange_at_landing_km"]
[[doe.factors]]
name = "trajectory.staging_flight_path_angle_deg"
levels = 2
lower = 78
upper = 80
[[doe.factors]]
name = "first_stage.propellant_mass_kg"
levels = 2
lower = 29500
upper = 30000
""")
    result = run_doe(path, tmp_path / "out", progress=False)
    rows = list(csv.DictReader(result.csv_path.open()))
    assert len(rows) == 4
    assert {"case_id", "status", "message", "trajectory.staging_flight_path_angle_deg",
            "staging.velocity_m_s", "upper_stage.delta_v_m_s.total"} <= set(rows[0])
    v = {(float(r["trajectory.staging_flight_path_angle_deg"]), float(r["first_stage.propellant_mass_kg"])):
         float(r["staging.velocity_m_s"]) for r in rows}
    assert v[(78.0, 30000.0)] > v[(78.0, 29500.0)]  # more propellant, faster staging
    names = sorted(p.name for p in result.plots)
    assert sum(n.startswith("sweep_") for n in names) == 2
    assert sum(n.startswith("contour_") for n in names) == 2
    assert all(p.stat().st_size > 10_000 for p in result.plots)
    assert np.isfinite([float(r["staging.velocity_m_s"]) for r in rows]).all()
