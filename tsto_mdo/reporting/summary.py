"""The run summary (docs/summary_json.md): JSON writing and a readable table."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import registry
from ..outdir import atomic_write_text


def _plain(value: Any) -> Any:
    """numpy scalars/arrays -> JSON-able Python values; NaN/inf -> None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def flatten(summary: dict, prefix: str = "") -> dict[str, Any]:
    """Nested summary -> {"first_stage.dry_mass_kg": ...} with dotted keys."""
    out: dict[str, Any] = {}
    for key, value in summary.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(flatten(value, path))
        else:
            out[path] = value
    return out


def write_summary(summary: dict, out_dir: str | Path) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "summary.json"
    atomic_write_text(path, json.dumps(_plain(summary), indent=2) + "\n")  # readers never see half
    return path


def _fmt(value: Any) -> str:
    if isinstance(value, bool) or isinstance(value, np.bool_):
        return "yes" if value else "NO"
    if isinstance(value, (int, np.integer)):
        return f"{value:d}"
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            return "n/a"
        if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
            return f"{v:.4g}"
        return f"{v:,.1f}" if abs(v) >= 100 else f"{v:.3f}"
    return str(value)


def format_table(title: str, rows: list[tuple[str, Any]] | dict[str, Any], width: int = 44) -> str:
    """A titled two-column table."""
    items = list(rows.items()) if isinstance(rows, dict) else rows
    lines = [title, "-" * (width + 16)]
    for label, value in items:
        lines.append(f"  {label:<{width}}{_fmt(value):>14}")
    return "\n".join(lines)


def format_stage_columns(title: str, first: dict[str, Any], upper: dict[str, Any], width: int = 36) -> str:
    """Two stages side by side; keys missing in one stage print as '-'."""
    keys = list(dict.fromkeys(list(first) + list(upper)))
    lines = [title, f"  {'':<{width}}{'first stage':>14}{'upper stage':>14}", "-" * (width + 30)]
    for k in keys:
        a = _fmt(first[k]) if k in first else "-"
        b = _fmt(upper[k]) if k in upper else "-"
        lines.append(f"  {k:<{width}}{a:>14}{b:>14}")
    return "\n".join(lines)


STAGE_ROWS = registry.stage_report_rows()  # (label [units], key within a stage)


# The upper stage's engine has a vacuum nozzle and is lit above ~80 km: its sea-level
# thrust and Isp (summary.json keeps them) are the nozzle's over-expanded figures at 1 atm,
# negative for the baseline, and print as "-".
VACUUM_ONLY = ("thrust_sl_kN", "isp_sl_s")
VACUUM_NOTE = "  (upper stage: vacuum engine, lit above the atmosphere: no sea-level figures)"


def vehicle_report(summary: dict) -> str:
    fs, us = summary.get("first_stage", {}), summary.get("upper_stage", {})

    def pick(st, skip=()):
        return {label: st[key] for label, key in STAGE_ROWS if key in st and key not in skip}
    rows_fs, rows_us = pick(fs), pick(us, skip=VACUUM_ONLY)
    table = format_stage_columns("Vehicle", rows_fs, rows_us)
    if any(k in us for k in VACUUM_ONLY) and any(k in fs for k in VACUUM_ONLY):
        table += "\n" + VACUUM_NOTE
    parts = [f"tsto-mdo vehicle: {summary.get('case', '')}", table]
    mb1, mb2 = fs.get("mass_breakdown_kg", {}), us.get("mass_breakdown_kg", {})
    if mb1 or mb2:
        parts.append(format_stage_columns("Mass breakdown [kg] (Table 2.1)", mb1, mb2))
    loop = summary.get("mass_loop")
    if loop:
        parts.append(format_table("Mass loop (OpenMDAO nonlinear solver)", loop))
    return "\n\n".join(parts)
