"""Data shipped with the package: the thesis's published figures (a copy of the thesis tables)."""
from __future__ import annotations

import tomllib
from importlib import resources


def thesis_tables() -> dict:
    """The published thesis figures, ``thesis_tables.toml`` (package data, not tests/)."""
    return tomllib.loads(resources.files(__package__).joinpath("thesis_tables.toml").read_text())
