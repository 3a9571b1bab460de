"""Key paths and the model's variables: the OpenMDAO variable name and units of a case key or a summary key.

The case file (docs/case_file.md) and the run summary (docs/summary_json.md) name every quantity a user
sets or reads by a dotted key path: ``first_stage.wing.panels[0].span_m``,
``return.downrange_at_landing_km``. Each key is an entry of the registry
(:mod:`tsto_mdo.registry`), which gives its promoted variable and its units::

    first_stage.wing.panels[0].span_m       -> first_stage:wing:panels:span   [m], item 0
    first_stage.engine.chamber_pressure_MPa -> first_stage:engine:chamber_pressure [MPa]
    first_stage.delta_v_m_s.gravity_loss    -> first_stage:delta_v:gravity_loss [m/s]
    upper_stage.propellant_mass_fraction    -> upper_stage:propellant_mass_fraction

So the case key is also the optimizer's design-variable name, the DOE factor and output
name, the constraint name and the summary key. Which keys are model inputs or outputs is
asked of the model itself (:func:`model_names`), not listed by hand.
"""
from __future__ import annotations

import dataclasses
import re
from typing import Any, Iterator

import numpy as np

from . import registry
from .case import type_hints
from .registry import template  # noqa: F401  (a key path with its item index as [i])


def _entry(key: str) -> registry.Quantity:
    try:
        return registry.lookup(key)
    except KeyError:
        raise KeyError(f"'{key}' is not a case or summary key (tsto_mdo.registry)") from None


def variable(key: str) -> str:
    """The promoted variable name of a case or summary key path (its registry entry)."""
    return _entry(key).variable


def units(key: str) -> str | None:
    """The units of a key path, from its registry entry (None: dimensionless)."""
    return _entry(key).units


def item_index(key: str) -> int | None:
    """The list item a key path names (``panels[1]`` -> 1), None for a scalar key."""
    m = re.search(r"\[(\d+)\]", key)
    return int(m.group(1)) if m else None


def case_leaves(config: Any, prefix: str = "") -> Iterator[tuple[str, Any, dict, Any]]:
    """(key path, value, field metadata, type hint) of every leaf key of a case config,
    list items (wing panels, steering steps) indexed ``[i]``."""
    hints = type_hints(type(config))
    for f in dataclasses.fields(config):
        if f.metadata.get("internal"):
            continue
        path = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            yield from case_leaves(value, path)
        elif isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            for i, item in enumerate(value):
                yield from case_leaves(item, f"{path}[{i}]")
        else:
            yield path, value, dict(f.metadata), hints[f.name]


def case_value(config: Any, key: str) -> Any:
    """The value of a case key path in ``config``; a ``[i]`` template gives the list over items."""
    head, sep, tail = key.partition("[i]")
    obj = config
    for part in filter(None, re.split(r"\.|(?=\[)", head)):
        obj = obj[int(part[1:-1])] if part.startswith("[") else getattr(obj, part)
    if not sep:
        return obj
    return [case_value(item, tail.lstrip(".")) for item in obj]


def input_value(config: Any, key: str, size: int | None = None) -> np.ndarray | float:
    """A case key's value as the model input takes it: a float, or for a ``[i]`` key the
    array over items (zeros of ``size`` for an empty list, e.g. no steering steps)."""
    value = case_value(config, template(key))
    if isinstance(value, list):
        arr = np.asarray(value, float)
        return arr if arr.size else np.zeros(size or 1)
    return float(value)


def model_names(prob, io: str) -> dict[str, dict]:
    """Promoted ``io`` ("input"/"output") names of a set-up problem -> metadata with the
    owning discipline (``source``: first subsystem of the variable's absolute path) and units."""
    out: dict[str, dict] = {}
    meta = prob.model.get_io_metadata(iotypes=(io,), metadata_keys=["units", "shape"],
                                      return_rel_names=False)
    for abs_name, m in meta.items():
        comp = abs_name.rsplit(".", 1)[0].split(".")[-1]
        out.setdefault(m["prom_name"], {"units": m["units"], "shape": m["shape"], "source": comp})
    return out


def read(prob, key: str, path: str = "") -> float:
    """The value of a summary or case key in a run problem, in the key's units
    (``path``: pathname of the group holding the variables, "" for the model)."""
    source = variable(key)
    value = prob.get_val(f"{path}.{source}" if path else source, units=units(key))
    return float(np.ravel(value)[0])


def nest(flat: dict[str, Any]) -> dict:
    """``{"a.b": 1, "a.c": 2}`` -> ``{"a": {"b": 1, "c": 2}}`` (summary key paths to objects)."""
    out: dict = {}
    for key, value in flat.items():
        *heads, last = key.split(".")
        node = out
        for h in heads:
            node = node.setdefault(h, {})
        node[last] = value
    return out


def schema_keys(cls: type, prefix: str = "") -> Iterator[str]:
    """Every leaf key path (``[i]`` for list items) of the case schema class ``cls``."""
    return (key for key, _field, _hint in registry.case_fields(cls, prefix))
