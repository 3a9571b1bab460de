"""Model inputs named and set by their case key (tsto_mdo.names): one name per quantity.

A component declares a case input by its key path (``add_case_input(self,
"first_stage.wing.panels[i].span_m", shape=n)``): the variable is named
``first_stage:wing:panels:span`` and takes the key's units unless the component asks for
others (OpenMDAO converts). The group at the top of a model then sets every such input's
default from the case (:func:`set_case_input_defaults`), so no list of inputs and values is
kept by hand, and a key a component declares always reaches the model.
"""
from __future__ import annotations

import typing
from typing import Any, Callable

import openmdao.api as om

from .. import names
from ..case import type_hints


def add_case_input(comp: om.ExplicitComponent, key: str, val: Any = 1.0, *, units: str | None = "key",
                   value: Callable[[Any], Any] | None = None, **kwargs) -> str:
    """Add the input of case key ``key`` (``[i]`` for a list item array) to ``comp``.

    ``units``: the component's own units (default: the key's); ``value``: the model value of
    the key when it is not the case value itself (e.g. ``"sso"`` -> an inclination), in
    the key's units. Returns the variable name.
    """
    name = names.variable(key)
    comp.add_input(name, val, units=names.units(key) if units == "key" else units, **kwargs)
    if not hasattr(comp, "case_inputs"):
        comp.case_inputs = {}
    comp.case_inputs[names.template(key)] = value
    return name


def case_input_keys(group: om.Group) -> dict[str, Callable | None]:
    """Case key template -> value rule of every case input under ``group`` (set up)."""
    keys: dict[str, Callable | None] = {}
    for comp in group.system_iter(recurse=True, typ=om.ExplicitComponent):
        keys.update(getattr(comp, "case_inputs", {}))
    return keys


def set_case_input_defaults(group: om.Group, config, skip: tuple[str, ...] = ()) -> None:
    """Set the default of every case input under ``group`` from ``config`` (call in
    ``configure``); ``skip``: variables that an output of the model sets in this model."""
    for key, rule in case_input_keys(group).items():
        name = names.variable(key)
        if name in skip:
            continue
        value = rule(config) if rule else names.input_value(config, key)
        group.set_input_defaults(name, value, units=names.units(key))


def case_choices(section: type, field: str) -> tuple:
    """The values a case key of ``Literal`` type allows (the schema's own list), for the
    ``values`` of a component option that holds the key's choice."""
    return typing.get_args(type_hints(section)[field])


def _option_kwargs(key: str, default: Any, meta: dict, hint: Any) -> dict:
    """declare() arguments of the option holding case key ``key``: the schema's default, its
    type or allowed values, its range, and a description naming the key."""
    kw = {"default": default, "desc": f"{key} (tsto_mdo.case)"}
    if typing.get_origin(hint) is typing.Literal:
        kw["values"] = typing.get_args(hint)
        return kw
    kw["types"] = (int, float) if hint is float else typing.get_origin(hint) or hint
    if hint in (int, float):  # a list key's range is per item: the loader checks it
        kw.update(lower=meta.get("lo"), upper=meta.get("hi"))
        if meta.get("lo") is not None or meta.get("hi") is not None:
            kw["desc"] += f", in [{meta.get('lo')}, {meta.get('hi')}]" + (" (lower bound excluded)"
                                                                         if meta.get("lo_open") else "")
    return kw


def schema_options(section: Any, prefix: str, skip: tuple[str, ...] = ()) -> tuple[tuple[str, str, dict], ...]:
    """(option name, key path under the section, declare() arguments) of every key of a case
    section (``section``: its default instance; ``prefix``: its table, e.g. ``"aero"``) but
    ``skip``: the switches and settings a component takes as options, visible in the N2.
    Nested tables are flattened with ``_`` (``reentry.max_aoa_deg`` -> ``reentry_max_aoa_deg``)."""
    out = [(path.replace(".", "_"), path, _option_kwargs(f"{prefix}.{path}", default, meta, hint))
           for path, default, meta, hint in names.case_leaves(section) if path not in skip]
    if len({name for name, _p, _kw in out}) != len(out):
        raise TypeError(f"two [{prefix}] keys flatten to one option name; rename one in tsto_mdo.case")
    return tuple(out)
