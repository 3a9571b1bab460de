"""The `tsto vehicle` and `tsto aero` commands and the drivers run as scripts."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tsto_mdo.cli import main as cli_main

sys.path.insert(0, str(Path(__file__).parent))
from contract import VEHICLE_CONTRACT  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / "cases" / "baseline.toml"
VEHICLE_KEYS = VEHICLE_CONTRACT  # the contract keys `tsto vehicle` writes (tests/contract.py)


def test_vehicle_command_writes_the_vehicle_keys(tmp_path, capsys):
    assert cli_main(["vehicle", str(BASELINE), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "Mass breakdown [kg] (Table 2.1)" in printed and "landing_gear" in printed
    assert "NonlinearBlockGS" in printed  # the mass-loop solver and its iterations are reported
    s = json.loads((tmp_path / "summary.json").read_text())
    for stage, keys in VEHICLE_KEYS.items():
        for k in keys:
            assert k in s[stage], f"{stage}.{k}"
    assert s["first_stage"]["total_mass_kg"] == pytest.approx(
        s["first_stage"]["dry_mass_kg"] + s["first_stage"]["propellant_mass_kg"] + s["upper_stage"]["total_mass_kg"],
        rel=1e-9)
    assert s["mass_loop"]["residual_norm_rel"] < 1e-8
    assert "staging" not in s  # the vehicle alone: no trajectory was flown


def test_aero_command_writes_tables_plot_and_summary(tmp_path, capsys):
    assert cli_main(["aero", str(BASELINE), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "Maximum lift-to-drag ratio per Mach" in printed and "M =  0.30" in printed
    s = json.loads((tmp_path / "summary.json").read_text())
    assert 6.6 <= s["aero"]["max_lift_to_drag_subsonic"] <= 10.0  # thesis glide ratio 7.8 +/- 1.2 region
    assert s["aero"]["max_lift_to_drag_mach_0_3"] <= s["aero"]["max_lift_to_drag_subsonic"] + 1e-12
    per_mach = np.loadtxt(tmp_path / "aero_mach.csv", delimiter=",", skiprows=1, ndmin=2)
    with (tmp_path / "aero_cl.csv").open() as fh:
        rows = list(csv.reader(fh))
    # one row per Mach of the per-Mach table, alpha -10 .. 45 deg in 1 deg columns
    assert [float(r[0]) for r in rows[1:]] == pytest.approx(per_mach[:, 0].tolist())
    assert [float(a) for a in rows[0][1:]] == pytest.approx(list(range(-10, 46)))
    cl = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    assert np.all(np.isfinite(cl))
    # symmetric vehicle: no lift at alpha 0, lift rising with alpha at every Mach
    assert np.all(np.abs(cl[:, 10]) < 0.05 * cl[:, 20]) and np.all(cl[:, 20] > 0.0)
    assert (tmp_path / "aero_polars.png").stat().st_size > 20_000


# a bad case file is exit 2 for every command: tests/bad_inputs/orbit_too_low_*.toml


def test_cli_module_runs_as_a_script(tmp_path):
    # the command line is tsto_mdo.cli alone (the drivers do not import it: tests/test_import_graph.py)
    proc = subprocess.run([sys.executable, "-m", "tsto_mdo.cli", "vehicle", str(BASELINE),
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "summary.json").read_text())["case"] == "baseline"
