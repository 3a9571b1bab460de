"""Every regression value of the suite names its provenance (tests/regression.py)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from regression import MIN_PROVENANCE, regression

TESTS = Path(__file__).resolve().parent


def _string(node, constants) -> str | None:
    """The text of a provenance argument: a literal, an implicit concatenation, or a module
    constant holding one."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.Name):
        return constants.get(node.id)
    return None


def _calls():
    for path in sorted(TESTS.glob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        constants = {t.id: n.value.value for n in tree.body if isinstance(n, ast.Assign)
                     and isinstance(n.value, ast.Constant) and isinstance(n.value.value, str)
                     for t in n.targets if isinstance(t, ast.Name)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "regression":
                yield path.name, node, constants


def test_every_regression_value_names_its_provenance():
    calls = list(_calls())
    assert len(calls) >= 6  # the suite's regression values (test_upper_stage_guidance, ...)
    for name, node, constants in calls:
        if name == "test_provenance.py":
            continue
        kw = {k.arg: k.value for k in node.keywords}
        text = _string(kw.get("provenance"), constants) if "provenance" in kw else None
        assert text is not None and len(text.strip()) >= MIN_PROVENANCE, \
            f"{name}:{node.lineno}: regression() without a provenance string"
        assert {"rel", "abs"} & set(kw), f"{name}:{node.lineno}: regression() without a tolerance"


def test_regression_refuses_a_missing_provenance():
    with pytest.raises(ValueError, match="provenance must say"):
        regression(1.0, provenance="", rel=1e-3)
    with pytest.raises(ValueError, match="give rel or abs"):
        regression(1.0, provenance="tsto run cases/baseline.toml at commit 716ce82")
    assert 1.0005 == regression(1.0, provenance="tsto run cases/baseline.toml at commit 716ce82", rel=1e-3)
    assert 1.01 != regression(1.0, provenance="tsto run cases/baseline.toml at commit 716ce82", rel=1e-3)
