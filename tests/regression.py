"""Regression values: numbers the code itself produced, pinned so that a change shows.

A test that compares an output with a number which is neither a physical limit, an identity
nor published data (thesis tables: tsto_mdo/data/thesis_tables.toml) pins the code's own
result. It does so through :func:`regression`, which labels the number as such and carries
where it came from. tests/test_provenance.py checks that every call names its provenance.

A failing regression value does not say the model is wrong: it says an output moved. Find
the change that moved it; if the new number is right, re-measure it and update the value
and its provenance together (command, case, commit, date, machine).
"""
from __future__ import annotations

import pytest

MIN_PROVENANCE = 20  # characters: a command and a commit at least


def regression(value, *, provenance: str, rel: float | None = None, abs: float | None = None):  # noqa: A002
    """``pytest.approx(value, rel=rel, abs=abs)`` of a regression value; ``provenance`` says
    how ``value`` was obtained (e.g. "simulate_upper_stage at the STAGING state, guidance
    steps, commit 716ce82, 2026-12-18")."""
    if not isinstance(provenance, str) or len(provenance.strip()) < MIN_PROVENANCE:
        raise ValueError(f"regression({value!r}): provenance must say how the value was obtained "
                         f"(at least {MIN_PROVENANCE} characters), got {provenance!r}")
    if rel is None and abs is None:
        raise ValueError(f"regression({value!r}): give rel or abs, the change it tolerates")
    return pytest.approx(value, rel=rel, abs=abs)
