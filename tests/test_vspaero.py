"""VSPAERO back end (tsto_mdo.aero.vspaero, vsp_model): runs VSPAERO when OpenVSP is
importable, skips cleanly when it is not (CI). The reference is the AVL back end on the
same vehicle (exposed wing + fuselage plate)."""
import importlib.util
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest

from regression import regression
from tsto_mdo.aero.avl import AVLBackend, AVLMesh, build_input_dict
from tsto_mdo.aero.backend import get_backend
from tsto_mdo.aero.geometry import aero_geometry_from_case
from tsto_mdo.aero.vspaero import INSTALL_HINT, VSPAeroUnavailable
from tsto_mdo.case import load_case
from tsto_mdo.physics.geometry import body_shape

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
# Baseline fuselage (Table 4.1): 2.4 m diameter, 15.6 m long, nose 1.4 D (Eq. 2.16)
BODY = body_shape(15.6, 1.4 * 2.4, np.pi * 1.2**2, np.pi * 2.4)
HAVE_OPENVSP = importlib.util.find_spec("openvsp") is not None
needs_openvsp = pytest.mark.skipif(not HAVE_OPENVSP, reason="OpenVSP (openvsp) not installed")
COARSE = {"wing_spanwise": 12, "wing_chordwise": 6, "nose_chordwise": 4}  # cheap, for plumbing


def case_geometry(name):
    return aero_geometry_from_case(load_case(CASES / f"{name}.toml"), BODY)


@pytest.fixture(scope="module")
def baseline():
    return case_geometry("baseline")


@pytest.fixture()
def fresh_cache(monkeypatch, tmp_path):
    """Nothing cached: the in-process polars cleared, an empty disk cache."""
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    monkeypatch.setenv("TSTO_AERO_CACHE", str(tmp_path / "aero_cache"))
    VSPAeroBackend.clear_cache()
    yield
    VSPAeroBackend.clear_cache()


# ------------------------------------------------------------------ without OpenVSP
def test_install_hint_is_complete():
    for needed in ("openvsp.org", "openvsp_config", "utilities", "degen_geom", "python/openvsp",
                   "six", "libxml2", "libcminpack1", "--no-deps", 'backend = "avl"'):
        assert needed in INSTALL_HINT, needed


@pytest.mark.skipif(HAVE_OPENVSP, reason="OpenVSP is installed: the unavailable path cannot run")
def test_unavailable_is_a_clear_error():
    with pytest.raises(VSPAeroUnavailable, match="openvsp.org"):
        get_backend("vspaero")


# ------------------------------------------------------------------ geometry
@needs_openvsp
def test_model_is_avls_vehicle_and_keeps_every_sections_thickness(baseline):
    import openvsp as vsp

    from tsto_mdo.aero.vsp_model import VSPMesh, build_model
    from tsto_mdo.aero.vspaero import _API_LOCK
    with _API_LOCK:
        # 24 strips: 5 inside the body, the nose outline through the stations of AVLMesh(body_sections=5)
        m = build_model(vsp, baseline, VSPMesh(wing_spanwise=24, wing_chordwise=12))
        surf = vsp.GetXSecSurf(m["wing"], 0)
        tc = [vsp.GetParmVal(vsp.GetXSecParm(vsp.GetXSec(surf, k), "ThickChord"))
              for k in range(vsp.GetNumXSec(surf))]
        span = vsp.GetParmVal(m["wing"], "TotalSpan", "WingGeom")
        bare = build_model(vsp, baseline, VSPMesh(), fuselage=False)  # the mesh study's bare wing
        n_geoms = len(vsp.FindGeoms())
        vsp.ClearVSPModel()
    assert bare["nose"] is None and n_geoms == 1
    assert bare["area"] == pytest.approx(40.68975, rel=1e-9) and bare["span"] == pytest.approx(11.35)
    assert np.allclose(tc, 0.08, atol=1e-9)  # the case's t/c, the tip section included
    assert span == pytest.approx(11.35, rel=1e-9)
    assert m["wing_area"] == pytest.approx(40.68975, rel=1e-9)
    # the same planform as AVL's exposed wing + body plate (its nose outline through the
    # same 5 stations: one per wing strip inside the body), except that the wing trailing
    # edge runs straight to the centreline where AVL's plate ends at the base
    _, avl = build_input_dict(baseline, AVLMesh(body_sections=5))
    pf = baseline.planform
    r = 0.5 * baseline.body.diameter
    overhang = (np.interp(r, pf.y_stations, pf.x_le_stations) + np.interp(r, pf.y_stations, pf.chord_stations)
                - pf.root_chord)  # wing TE behind the base at the body side
    assert overhang == pytest.approx(0.2968, abs=1e-3)
    assert m["area"] == pytest.approx(2 * avl["area"] + r * overhang, rel=1e-9)


@needs_openvsp
def test_symmetric_vehicle_has_no_side_force_and_lattice_matches(baseline, tmp_path, monkeypatch, capfd):
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    monkeypatch.chdir(tmp_path)
    # the whole vehicle (symmetry=False): the half model's side force is one side's
    cols = VSPAeroBackend(symmetry=False).run_columns(baseline, [0.3], alphas_deg=[5.0])
    for name in ("CStot", "CSiw", "CMxtot", "CMztot"):  # side force, roll and yaw moments
        assert abs(cols[name][0]) < 1e-4, (name, cols[name])
    assert cols["CLi"][0] > 0.25  # and it does lift
    model = cols["_model"]
    assert model["lattice_area"] == pytest.approx(model["area"], rel=1e-6)
    # nothing in the working directory, nothing printed
    assert os.listdir(tmp_path) == []
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@needs_openvsp
def test_friction_model_is_the_projects_wetted_vehicle(baseline, tmp_path, monkeypatch):
    import openvsp as vsp

    from tsto_mdo.aero.vsp_model import build_friction_model
    from tsto_mdo.aero.vspaero import _API_LOCK
    from tsto_mdo.physics.friction import exposed_wing
    monkeypatch.chdir(tmp_path)
    with _API_LOCK:
        m = build_friction_model(vsp, baseline)
        width = vsp.GetParmVal(m["body"], "Y_Len", "BBox")
        length = vsp.GetParmVal(m["body"], "X_Len", "BBox")
        vsp.SetAnalysisInputDefaults("CompGeom")
        rid = vsp.ExecAnalysis("CompGeom")
        names = vsp.GetStringResults(rid, "Comp_Name")
        wet = dict(zip(names, vsp.GetDoubleResults(rid, "Wet_Area")))
        theo = {}
        for n, a in zip(names, vsp.GetDoubleResults(rid, "Theo_Area")):
            theo[n] = theo.get(n, 0.0) + a
        vsp.ClearVSPModel()
    b = baseline.body
    assert width == pytest.approx(b.diameter, rel=1e-6) and length == pytest.approx(b.length)
    # the project's body (its wetted area) plus the flat 2.4 m base disc
    assert wet["fuselage"] == pytest.approx(b.wetted_area + b.base_area, rel=0.01)
    ex = exposed_wing(baseline.root_chords, baseline.tip_chords, baseline.spans,
                      baseline.le_sweeps, 0.5 * b.diameter)
    assert theo["exposed_wing"] == pytest.approx(2 * ex.total_area * (1 + 0.04), rel=0.03)
    assert "vertical_tail" in wet


@needs_openvsp
def test_vspaero_friction_drag_beside_the_buildup(baseline, fresh_cache):
    from tsto_mdo.aero.drag_buildup import zero_lift_drag
    from tsto_mdo.aero.reynolds import reference_reynolds_per_m
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    mach = np.array([0.3, 0.6])
    p = VSPAeroBackend(friction="vspaero").polar(baseline, mach)
    cdo = p.info["cd_friction"]
    # each Mach at the project's reference Reynolds number (10 km, that Mach) on c_ref
    re = reference_reynolds_per_m(mach) * baseline.planform.mac
    assert np.allclose(p.info["friction_reynolds_cref"], re, rtol=1e-12)
    assert cdo[1] < cdo[0]  # twice the Reynolds number, thinner boundary layer
    zl = zero_lift_drag(baseline, mach, reference_reynolds_per_m(mach))
    buildup = zl.friction + zl.parts["form_interference"]  # what VSPAERO's CDo estimates
    # measured 0.0092 against the build-up's 0.0136 at M 0.3 (VSPAERO's own flat-plate
    # estimate with fixed allowances, no form factors): within a factor 0.5-1 of it
    assert np.all((0.5 < cdo / buildup) & (cdo / buildup < 1.0))
    assert "cd_friction" not in VSPAeroBackend().polar(baseline, mach).info


# ------------------------------------------------------------------ against AVL
@needs_openvsp
def test_lift_slope_and_induced_drag_against_avl(baseline):
    mach = [0.3, 0.6]
    v = get_backend("vspaero").polar(baseline, mach)
    a = AVLBackend().polar(baseline, mach)
    assert v.info["backend"] == "vspaero"
    # C_L_alpha: within 3 % of AVL on the same vehicle (measured 0.03 % at M 0.3)
    assert np.allclose(v.cl_alpha, a.cl_alpha, rtol=0.03)
    two = get_backend("vspaero", alphas_deg=(2.0, 4.0)).polar(baseline, [0.3])
    assert abs(two.cl0[0]) < 2e-3  # linear through the origin: one angle is enough
    assert two.cl_alpha[0] == pytest.approx(v.cl_alpha[0], rel=2e-3)
    assert two.k_induced[0] == pytest.approx(v.k_induced[0], rel=5e-3)
    assert v.cl_alpha[1] > v.cl_alpha[0] * 1.05  # compressibility raises the slope
    # k from VSPAERO's wake drag CDiw: a span efficiency below 1 (the surface CDi gave
    # impossible e > 1 on coarse meshes); on the converged default mesh measured 19.6 % /
    # 23.1 % above AVL's k at M 0.3 / 0.6 (e 0.83 vs 0.99), the difference the README reports
    e = 1.0 / (np.pi * baseline.planform.aspect_ratio * v.k_induced)
    assert np.all((e > 0.8) & (e < 1.0))
    assert v.k_induced / a.k_induced == pytest.approx([1.196, 1.231], rel=0.02)


@needs_openvsp
def test_cranked_alternative_wing_against_avl():
    g = case_geometry("alternative_wing")  # two panels, unswept inboard trailing edge
    assert np.atleast_1d(g.root_chords).size == 2
    v = get_backend("vspaero").polar(g, [0.3])
    a = AVLBackend().polar(g, [0.3])
    assert v.info["lattice_area"] > g.planform.area  # wing + nose plate, checked in polar()
    assert v.cl_alpha[0] == pytest.approx(a.cl_alpha[0], rel=0.03)  # measured +1.6 %
    # a regression value (the two lattices' induced-drag factors differ by +7.9 %; a change: a
    # back end's mesh or solver moved)
    assert v.k_induced[0] / a.k_induced[0] == regression(
        1.079, rel=0.02, provenance="VSPAERO against AVL polars of cases/alternative_wing.toml at M 0.3, "
                                    "first pinned at commit a4d3757 (2026-12-16)")


@needs_openvsp
def test_xz_symmetry_half_model_gives_the_whole_vehicles_polar(baseline, fresh_cache):
    """VSPAERO's XZ symmetry (the default) solves the half vehicle: the same lift and
    wake-induced drag as the whole one, the whole lattice area (twice the half's)."""
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    assert VSPAeroBackend().symmetry is True
    half = VSPAeroBackend(**COARSE, symmetry=True).run_columns(baseline, [0.3, 0.9])
    whole = VSPAeroBackend(**COARSE, symmetry=False).run_columns(baseline, [0.3, 0.9])
    assert half["_model"]["symmetry"] and not whole["_model"]["symmetry"]
    area = whole["_model"]["lattice_area"]
    assert half["_model"]["lattice_area"] == pytest.approx(area, rel=1e-8)
    for name in ("CLi", "CDiw", "CMytot"):
        assert np.allclose(half[name], whole[name], rtol=1e-3, atol=1e-6), name


def test_case_default_mesh_is_the_back_ends():
    from tsto_mdo.aero.vsp_model import VSPMesh
    a = load_case(CASES / "baseline.toml").aero
    assert (a.vsp_wing_spanwise, a.vsp_wing_chordwise, a.vsp_nose_chordwise) == (64, 24, 8)
    m = VSPMesh()
    assert (m.wing_spanwise, m.wing_chordwise, m.nose_chordwise) == (64, 24, 8)


@pytest.mark.slow
@needs_openvsp
def test_default_mesh_is_converged(baseline, fresh_cache):
    """The study of aero/vspaero.py: the default (64 x 24 / 8) within 1 % of the finest
    spanwise mesh (96 strips; M 0.1 and 0.3, bare wing and vehicle) and of 32 chordwise
    panels (vehicle, M 0.3) on C_L_alpha and k; 48 x 24, within 1 % at M 0.3, is not at
    M 0.1 (k 5.5 % low, measured), nor was the former default 24 x 12 (6 %)."""
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    mach = [0.1, 0.3]
    for fuselage in (True, False):
        default = VSPAeroBackend(fuselage=fuselage).polar(baseline, mach)
        assert (default.info["mesh"].wing_spanwise, default.info["mesh"].wing_chordwise) == (64, 24)
        fine = VSPAeroBackend(fuselage=fuselage, wing_spanwise=96).polar(baseline, mach)
        assert np.allclose(default.cl_alpha, fine.cl_alpha, rtol=0.01, atol=0), fuselage
        assert np.allclose(default.k_induced, fine.k_induced, rtol=0.01, atol=0), fuselage
        for coarser in ({"wing_spanwise": 48}, {"wing_spanwise": 24, "wing_chordwise": 12}):
            c = VSPAeroBackend(fuselage=fuselage, **coarser).polar(baseline, [0.1])
            assert c.k_induced[0] < 0.96 * fine.k_induced[0], (fuselage, coarser)
    default = VSPAeroBackend().polar(baseline, [0.3])
    chord = VSPAeroBackend(wing_chordwise=32).polar(baseline, [0.3])
    assert default.cl_alpha[0] == pytest.approx(chord.cl_alpha[0], rel=0.01)
    assert default.k_induced[0] == pytest.approx(chord.k_induced[0], rel=0.01)


# ------------------------------------------------------------------ one call, isolation
@needs_openvsp
def test_one_solver_call_per_table_and_a_shared_cache(baseline, fresh_cache, monkeypatch):
    import tsto_mdo.aero.vspaero as va
    calls = []
    real = subprocess.run

    def counting(cmd, *args, **kw):
        calls.append(cmd)
        return real(cmd, *args, **kw)

    monkeypatch.setattr(va.subprocess, "run", counting)
    p = va.VSPAeroBackend(**COARSE).polar(baseline, [0.2, 0.5, 0.8])
    assert len(calls) == 1 and p.mach.size == 3
    assert np.all(np.diff(p.cl_alpha) > 0)
    # a new instance with the same options reuses the polars (the table builder makes one
    # per table); other options or another thickness are another vehicle
    q = va.VSPAeroBackend(**COARSE).polar(baseline, [0.5, 0.2])
    assert len(calls) == 1 and q.cl_alpha[0] == p.cl_alpha[1]
    va.VSPAeroBackend(**{**COARSE, "wing_chordwise": 8}).polar(baseline, [0.5])
    assert len(calls) == 2


@needs_openvsp
def test_concurrent_threads_give_identical_results(baseline, fresh_cache):
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    ref = VSPAeroBackend(**COARSE).polar(baseline, [0.3, 0.7])
    VSPAeroBackend.clear_cache()
    out, errors = [None, None], []

    def run(i):
        try:
            out[i] = VSPAeroBackend(**COARSE).run_columns(baseline, [0.3, 0.7])
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not errors
    for name in ("CLi", "CDiw", "Mach", "AoA"):
        assert np.array_equal(out[0][name], out[1][name]), name
    sel = out[0]["Mach"] == 0.3
    assert out[0]["CLi"][sel][0] / np.radians(4.0) == pytest.approx(ref.cl_alpha[0], rel=1e-9)


_CHILD = """
import json, sys, numpy as np
sys.path.insert(0, {root!r})
from tsto_mdo.aero.vspaero import VSPAeroBackend
from tsto_mdo.aero.geometry import aero_geometry_from_case
from tsto_mdo.case import load_case
from tsto_mdo.physics.geometry import body_shape
body = body_shape(15.6, 1.4 * 2.4, np.pi * 1.2**2, np.pi * 2.4)
g = aero_geometry_from_case(load_case({case!r}), body)
p = VSPAeroBackend(**{opts!r}).polar(g, [0.3, 0.7])
print(json.dumps([list(p.cl_alpha), list(p.k_induced)]))
"""


@needs_openvsp
def test_two_concurrent_processes_in_one_directory_agree(tmp_path):
    import json
    code = _CHILD.format(root=str(ROOT), case=str(CASES / "baseline.toml"), opts=COARSE)
    procs = [subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    res = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-2000:]
        res.append(json.loads(out.strip().splitlines()[-1]))
    assert res[0] == res[1]
    assert os.listdir(tmp_path) == []  # no solver files in the shared working directory


@needs_openvsp
def test_solver_log_only_when_asked(baseline, fresh_cache, tmp_path):
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    log = tmp_path / "log"
    VSPAeroBackend(**COARSE, log_dir=str(log)).polar(baseline, [0.3, 0.5])
    (run,) = list(log.iterdir())  # one call, one folder
    text = (run / "vspaero.log").read_text()
    assert "VSPAERO" in text and len(text) > 10_000  # the solver's whole output
    setup = (run / "vehicle.vspaero").read_text()
    assert "Mach = 0.3, 0.5" in setup and "AoA = 4" in setup


# ------------------------------------------------------------------ failures are clear
@needs_openvsp
def test_solver_timeout_is_an_analysis_error(baseline, fresh_cache):
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    with pytest.raises(om.AnalysisError, match="did not finish within"):
        VSPAeroBackend(timeout_s=0.01).polar(baseline, [0.3])


@needs_openvsp
def test_bad_options_name_the_key():
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    with pytest.raises(ValueError, match="wing_spanwise"):
        VSPAeroBackend(wing_spanwise=1)
    with pytest.raises(ValueError, match="wake_iterations"):
        VSPAeroBackend(wake_iterations=1)  # VSPAERO would run 3 anyway
    with pytest.raises(ValueError, match="alphas_deg"):
        VSPAeroBackend(alphas_deg=(0.0,))
    with pytest.raises(ValueError, match="friction"):
        VSPAeroBackend(friction="xfoil")


def _fake_install(tmp_path, drop):
    """A copy of the installed openvsp package (files symlinked) without ``drop``."""
    import openvsp
    src = Path(openvsp.__file__).parent
    dst = tmp_path / "site" / "openvsp"
    dst.mkdir(parents=True)
    for f in src.iterdir():
        if f.name not in (drop, "__pycache__"):
            (dst / f.name).symlink_to(f)
    return tmp_path / "site"


_CHECK = """
import sys
sys.path.insert(0, {site!r}); sys.path.insert(1, {root!r})
{block}
from tsto_mdo.aero.vspaero import VSPAeroUnavailable, check_install
try:
    path = check_install()
except VSPAeroUnavailable as exc:
    print("UNAVAILABLE", exc)
else:
    if {solve!r}:  # a whole polar through this install
        import numpy as np
        from tsto_mdo.aero.vspaero import VSPAeroBackend
        from tsto_mdo.aero.geometry import aero_geometry_from_case
        from tsto_mdo.case import load_case
        from tsto_mdo.physics.geometry import body_shape
        body = body_shape(15.6, 1.4 * 2.4, np.pi * 1.2**2, np.pi * 2.4)
        g = aero_geometry_from_case(load_case({case!r}), body)
        p = VSPAeroBackend(**{opts!r}).polar(g, [0.3])
        print("CLA", p.cl_alpha[0])
    print("OK", path)
"""


def _check_in_child(tmp_path, drop=None, block="", solve=False):
    site = _fake_install(tmp_path, drop) if drop else tmp_path
    code = _CHECK.format(site=str(site), root=str(ROOT), block=block, solve=solve,
                         case=str(CASES / "baseline.toml"), opts=COARSE)
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, timeout=120, check=False)  # a hang fails here, it does not block
    assert p.returncode == 0, p.stderr[-2000:]
    return p.stdout.strip().splitlines()


@needs_openvsp
def test_missing_solver_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", "/usr/bin:/bin")  # no other vspaero on the PATH
    line = _check_in_child(tmp_path, drop="vspaero")[-1]
    assert line.startswith("UNAVAILABLE") and "'vspaero' was not found" in line
    assert "openvsp.org" in line


@needs_openvsp
def test_missing_viewer_does_not_hang(tmp_path):
    # OpenVSP itself would wait forever without vspviewer; this back end does not need it
    lines = _check_in_child(tmp_path, drop="vspviewer", solve=True)
    assert lines[-1].startswith("OK") and lines[-1].endswith("vspaero")
    cla = float(lines[-2].split()[1])  # the polar was computed (coarse mesh)
    assert 3.1 < cla < 3.4


@needs_openvsp
@pytest.mark.parametrize("module", ["six", "degen_geom", "utilities"])
def test_missing_helper_package_is_a_clear_error(tmp_path, module):
    line = _check_in_child(tmp_path, block=f"sys.modules[{module!r}] = None")[-1]
    assert line.startswith("UNAVAILABLE") and f"'{module}'" in line and "pip install" in line


# ------------------------------------------------------------------ --solver-log
def _coarse_vspaero_case(tmp_path):
    case = tmp_path / "vsp_coarse.toml"
    case.write_text(f'extends = "{CASES / "baseline.toml"}"\n[case]\nname = "vsp_coarse"\n'
                    '[aero]\nbackend = "vspaero"\nvsp_wing_spanwise = 12\nvsp_wing_chordwise = 6\n'
                    'vsp_nose_chordwise = 4\nmach_subsonic = [0.3, 0.6]\n')
    return case


def _clear_aero_caches():
    from tsto_mdo.aero import tables
    from tsto_mdo.aero.vspaero import VSPAeroBackend
    tables.clear_cache()
    VSPAeroBackend.clear_cache()


def _solver_files(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*")
                  if p.name.startswith(("Unnamed", "vehicle.", "vspaero")) or p.suffix in
                  (".vspaero", ".polar", ".history", ".lod", ".vspgeom", ".vsp3", ".log"))


@needs_openvsp
def test_solver_log_flag_keeps_vspaero_files_under_out_only(tmp_path, monkeypatch, capsys):
    from tsto_mdo.cli import main as cli_main
    case = _coarse_vspaero_case(tmp_path)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("TSTO_AERO_CACHE", "off")  # each command solves
    _clear_aero_caches()
    with_log, without = tmp_path / "with_log", tmp_path / "without"
    try:
        assert cli_main(["aero", str(case), "--out", str(with_log), "--solver-log"]) == 0
        assert f"solver files of aero.backend = 'vspaero' in {with_log / 'vspaero_log'}" in capsys.readouterr().out
        _clear_aero_caches()  # solve again: a cached polar leaves no log
        assert cli_main(["aero", str(case), "--out", str(without)]) == 0
    finally:
        _clear_aero_caches()
    runs = sorted((with_log / "vspaero_log").iterdir())
    assert len(runs) == 1  # one solver call for the table (both Mach numbers)
    (run,) = runs
    assert {p.name for p in run.iterdir()} >= {"vspaero.log", "vehicle.vspaero", "vehicle.polar"}
    assert "Mach = 0.3, 0.6" in (run / "vehicle.vspaero").read_text()
    assert len((run / "vspaero.log").read_text()) > 10_000  # the solver's whole output
    # without the flag: no solver file anywhere under OUT, none in the current directory
    assert _solver_files(without) == []
    assert not (without / "vspaero_log").exists()
    assert os.listdir(cwd) == []
    # the flag changes nothing in the results
    s1 = json.loads((with_log / "summary.json").read_text())["aero"]
    s2 = json.loads((without / "summary.json").read_text())["aero"]
    assert s1 == s2 and s1["max_lift_to_drag_mach_0_3"] > 5.0
    for name in ("aero_cl.csv", "aero_cd.csv", "aero_mach.csv"):
        assert (with_log / name).read_bytes() == (without / name).read_bytes(), name


def test_solver_log_flag_with_avl_writes_nothing_and_says_so(tmp_path, capsys):
    from tsto_mdo.cli import main as cli_main
    assert cli_main(["aero", str(CASES / "baseline.toml"), "--out", str(tmp_path), "--solver-log"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [("tsto aero: --solver-log: aero.backend = 'avl' runs in-process and keeps no "
                    "solver log; nothing written")]
    assert not (tmp_path / "vspaero_log").exists() and _solver_files(tmp_path) == []
    assert (tmp_path / "summary.json").is_file()


def test_solver_log_reaches_the_backend_through_get_backend(tmp_path, monkeypatch):
    """The one construction path: get_backend gives the VSPAERO back end the directory of
    the enclosing solver_log, nothing outside it (no OpenVSP needed: constructor stubbed)."""
    import tsto_mdo.aero.vspaero as va
    from tsto_mdo.aero import backend
    seen = []

    class Stub:
        def __init__(self, **options):
            seen.append(options.get("log_dir"))

    monkeypatch.setattr(va, "VSPAeroBackend", Stub)
    monkeypatch.setattr(backend, "_INSTANCES", {})
    backend.get_backend("vspaero", wing_spanwise=12)
    with backend.solver_log(tmp_path / "log"):
        backend.get_backend("vspaero", wing_spanwise=12)
        backend.get_backend("avl")  # AVL takes no log_dir
    backend.get_backend("vspaero", wing_spanwise=12)  # the earlier instance again
    assert seen == [None, str(tmp_path / "log")]
    assert not (tmp_path / "log").exists()  # the directory is made only by a solver call
