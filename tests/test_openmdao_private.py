"""No private OpenMDAO member in tsto_mdo/ beyond the list of docs/architecture.md ("Private
OpenMDAO members still used"), each with its reason there and a test on what it does
(tests/test_mass_loop_report.py, tests/test_discipline_errors.py). A private member is a
``._name`` that an OpenMDAO class defines, reached on anything, or on ``self``/``cls`` where
the file neither assigns nor defines it (else it is the subclass's own), or a ``_name``
imported from an openmdao module;
the hooks OpenMDAO's driver template tells a driver writer to override are not private."""
from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import openmdao.api as om
from openmdao.core.driver import Driver, DriverResult
from openmdao.vectors.vector import Vector

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tsto_mdo"
# openmdao/utils/scaffolding_templates/Driver_template
TEMPLATE_HOOKS = {"_declare_options", "_setup_driver", "_setup_comm", "_get_name"}
# (file under tsto_mdo/, member) -> why no public path exists (docs/architecture.md)
ALLOWED = {
    ("groups/vehicle.py", "_iter_count"): "OpenMDAO keeps no public count of a solver's iterations",
    ("components/discipline.py", "_solve_nonlinear"): "no public hook around a group's nonlinear solve",
}


def _openmdao_names() -> set[str]:
    objects = (Driver(), om.DOEDriver(), om.Problem(reports=False), om.Group(), om.ExplicitComponent(), om.ImplicitComponent(),
               om.NonlinearBlockGS(), om.NewtonSolver(), om.DirectSolver(), om.SqliteRecorder, Vector, DriverResult)
    return {n for obj in objects for n in dir(obj) if n.startswith("_") and not n.startswith("__")}


def _private_uses(source: str) -> tuple[set[str], set[str]]:
    """(``_name`` after a ``.`` in the code (comments and strings skipped), not on self/cls;
    ``_name`` imported from an openmdao module)."""
    toks = [t for t in tokenize.generate_tokens(io.StringIO(source).readline)
            if t.type not in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT)]
    triples = [(a.string, k + 2) for k, (a, b, c) in enumerate(zip(toks, toks[1:], toks[2:]))
               if b.string == "." and c.type == tokenize.NAME and c.string.startswith("_")
               and not c.string.startswith("__")]
    # a subclass's own members: assigned on self or defined in this file
    own = {toks[k].string for a, k in triples if a in ("self", "cls") and toks[k + 1].string == "="}
    own |= set(re.findall(r"def (_\w+)", source))
    used = {toks[k].string for a, k in triples if a not in ("self", "cls") or toks[k].string not in own}
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("openmdao"):
            imported |= {a.name for a in node.names if a.name.startswith("_")}
            imported |= {p for p in node.module.split(".") if p.startswith("_")}
    return used, imported


def _uses() -> set[tuple[str, str]]:
    names = _openmdao_names()
    out = set()
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        attributes, imported = _private_uses(path.read_text())
        out |= {(rel, n) for n in attributes & names} | {(rel, n) for n in imported}
    return out


def test_the_scan_finds_a_private_access_and_skips_prose_and_own_attributes():
    source = ('"""docs may name System._call_user_function."""\n'
              "from openmdao.utils.coloring import _DEF_COMP_SPARSITY_ARGS\n"
              "x = solver._iter_count  # not prob._metadata\n"
              "self._prob = 1\n"
              "y = self._residuals + self._prob\n")
    assert _private_uses(source) == ({"_iter_count", "_residuals"}, {"_DEF_COMP_SPARSITY_ARGS"})


def test_no_private_openmdao_member_beyond_the_list():
    used = {(f, n) for f, n in _uses() if n not in TEMPLATE_HOOKS}
    assert used - set(ALLOWED) == set(), "private OpenMDAO members not listed in docs/architecture.md"
    assert set(ALLOWED) - used == set(), "listed but no longer used: take them off the list and the doc"


def test_every_listed_member_is_in_the_architecture_doc():
    doc = (ROOT / "docs" / "architecture.md").read_text()
    for _, member in ALLOWED:
        assert f"{member}`" in doc
