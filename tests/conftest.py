"""Test-wide settings."""
import atexit
import os
import shutil
import tempfile

# OpenMDAO writes HTML reports per problem by default; tests do not need them.
os.environ.setdefault("OPENMDAO_REPORTS", "0")
os.environ.setdefault("MPLBACKEND", "Agg")

# The disk cache of the vortex-lattice polars (tsto_mdo.aero.polar_cache): one empty folder
# per test session (inherited by the processes the tests start), never the user's cache.
AERO_CACHE = tempfile.mkdtemp(prefix="tsto-aero-cache-")
os.environ["TSTO_AERO_CACHE"] = AERO_CACHE
atexit.register(shutil.rmtree, AERO_CACHE, ignore_errors=True)


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def baseline_mission():
    """The Mission of cases/baseline.toml, set up and run once per session (~25 s: the aero
    tables): the stated point of the tests that take a component's inputs from the model.
    Read it, do not change it (copy a component out with tests/partials.py ``alone``)."""
    from pathlib import Path

    from tsto_mdo.case import load_case
    from tsto_mdo.groups.mission import build_mission_problem
    prob = build_mission_problem(load_case(Path(__file__).resolve().parents[1] / "cases" / "baseline.toml"))
    prob.run_model()
    return prob
