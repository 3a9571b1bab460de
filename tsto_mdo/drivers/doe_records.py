"""The records of a DOE sweep (:mod:`tsto_mdo.drivers.doe`): what is recorded and how it is read back.

Each structure group of a run attempt writes one SQLite file per rank and, before its
cases run, a JSON side file listing their case ids in generator order
(:func:`_write_json_atomic`); :func:`read_records` joins them (and the closed-point
records of :mod:`tsto_mdo.drivers.doe_close`) into one :class:`CaseRecord` per case id. A
record of an environment failure (:mod:`tsto_mdo.drivers.doe_failures`) is kept, marked,
until a later attempt records the point itself.
"""
from __future__ import annotations

import dataclasses
import json
import math
import re
import sqlite3
from pathlib import Path

import numpy as np

from .. import names, registry
from ..components.errors import discipline_from_traceback
from ..groups.mission import DISCIPLINES
from ..outdir import atomic_write_text
from ..reporting.mission_summary import KEYS_BY_DISCIPLINE
from .doe_failures import PREFIX, environment_failure_in

# --------------------------------------------------------------------------- outputs
# Recorded quantities: every summary key (docs/summary_json.md) the model computes, each read from the
# variable its registry entry names (tsto_mdo.registry), by the discipline that computes it
OUTPUT_DISCIPLINES: dict[str, str] = {key: d for d, keys in KEYS_BY_DISCIPLINE.items() for key in keys}
OUTPUTS = tuple(OUTPUT_DISCIPLINES)
DEFAULT_OUTPUTS = (
    "staging.velocity_m_s", "first_stage.delta_v_m_s.aerodynamic_loss",
    "first_stage.dry_mass_kg", "upper_stage.delta_v_m_s.total",
    registry.PROPELLANT_REMAINING, "return.effective_gliding_range_km",
    registry.DOWNRANGE_AT_LANDING, registry.PEAK_HEAT_FLUX,
)


def _write_json_atomic(path: Path, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=1))


# --------------------------------------------------------------------------- reading records
@dataclasses.dataclass
class CaseRecord:
    case_id: str
    success: bool
    message: str
    outputs: dict  # OUTPUTS name -> float (NaN where not computed)
    source: str  # the SQLite (or closed-point JSON) file it came from
    extra: dict = dataclasses.field(default_factory=dict)  # closure.* columns of a closed sweep
    environment: bool = False  # failed for the machine, not the design: pending again (doe_failures)


def short_message(msg: str) -> str:
    """The reason of a recorded failure: the exception line of OpenMDAO's traceback."""
    lines = [ln.strip() for ln in (msg or "").strip().splitlines() if ln.strip()]
    for ln in reversed(lines):
        if re.match(r"^[\w.]*(Error|Exception|Interrupt)\b", ln) or "Error:" in ln:
            return re.sub(r"^openmdao\.core\.analysis_error\.", "", ln)
    return lines[-1] if lines else ""


_PARTS = ("input",) + DISCIPLINES  # the model's execution order


def _valid_parts(success: bool, msg: str) -> tuple[str, ...]:
    """Model parts whose recorded outputs belong to the case.

    After a failure, the parts that ran before the failing one hold this case's values; the
    failing part and those after it hold the previous case's (stale), so they are dropped.
    The failing discipline is the type of the recorded error (a DisciplineAnalysisError);
    any other failure (a solver's, say) keeps only the inputs.
    """
    if success:
        return _PARTS
    discipline = discipline_from_traceback(msg)
    if discipline is None:
        return _PARTS[:1]
    return _PARTS[:_PARTS.index(discipline)]


def _parse_counter(name: str) -> int:
    return int(name.rsplit("|", 1)[1])


def _case_values(case, ok: bool) -> dict:
    """OUTPUTS name -> value of one recorded case (NaN where the case did not compute it)."""
    valid = _valid_parts(ok, case.msg)
    vals = {}
    for key, part in OUTPUT_DISCIPLINES.items():
        source = names.variable(key)
        # a key that echoes a model input is valid in every record, even a failed one
        part = part if source in case.outputs else "input"
        try:
            vals[key] = (float(np.asarray(case.get_val(source,
                                                       units=names.units(key))).ravel()[0])
                         if part in valid else math.nan)
        except (KeyError, RuntimeError, ValueError, TypeError):
            vals[key] = math.nan
    return vals


def read_records(records: Path) -> dict[str, CaseRecord]:
    """Every recorded case in ``records`` (all attempts, groups and ranks), by case id."""
    import openmdao.api as om
    out: dict[str, CaseRecord] = {}
    if not records.is_dir():
        return out
    for side in sorted(records.glob("*.json")):
        try:
            meta = json.loads(side.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        ids = meta["ids"]
        for fname in meta["files"]:
            path = records / fname
            if not path.is_file():
                continue
            try:
                reader = om.CaseReader(str(path))
                case_names = reader.list_cases("driver", recurse=False, out_stream=None)
            except Exception:  # a file cut short before its metadata: it holds no case
                continue
            for name in case_names:
                k = _parse_counter(name)  # record k of a file is its side file's k-th id
                if k >= len(ids):
                    continue
                cid = ids[k]
                if cid in out and not out[cid].environment:
                    continue  # first record wins (a duplicate: a retry, or two runs racing)
                case = reader.get_case(name)
                ok = bool(case.success)
                environment = not ok and environment_failure_in(case.msg)
                if cid in out and environment:
                    continue
                vals = _case_values(case, ok)
                message = "" if ok else (PREFIX if environment else "") + short_message(case.msg)
                out[cid] = CaseRecord(cid, ok, message, vals, path.name, environment=environment)
    from .doe_close import read_closed_records
    for cid, rec in read_closed_records(records).items():
        if cid not in out or (out[cid].environment and not rec.get("environment")):
            vals = {k: float(rec["outputs"].get(k, math.nan)) for k in OUTPUTS}
            out[cid] = CaseRecord(cid, bool(rec["success"]), rec["message"], vals, "closed", rec["extra"],
                                  environment=bool(rec.get("environment")))
    return out


def done_ids(records: dict[str, CaseRecord]) -> set[str]:
    """The case ids a sweep need not run again: every record but an environment failure's."""
    return {cid for cid, rec in records.items() if not rec.environment}


def count_recorded(records: Path, attempt: str) -> tuple[int, int]:
    """(cases recorded, of which failed) by one attempt, read straight from SQLite (progress)."""
    done = failed = 0
    for path in records.glob(f"{attempt}-*.sql*"):
        if path.suffix == ".json" or path.name.endswith("_meta"):
            continue
        try:
            con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=0.2)
            try:
                rows = con.execute("SELECT success FROM driver_iterations").fetchall()
            finally:
                con.close()
        except sqlite3.Error:
            continue
        done += len(rows)
        failed += sum(1 for (s,) in rows if not s)
    from .doe_close import count_closed
    closed_done, closed_failed = count_closed(records, attempt)
    return done + closed_done, failed + closed_failed
