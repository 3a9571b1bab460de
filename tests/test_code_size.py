"""The size rule of the code: every function in tsto_mdo/ is at most MAX_LINES long, from its
``def`` line to its last line (decorators not counted), methods and nested functions
included. The exceptions are listed in ALLOWED, each with its reason; an entry whose
function is already short enough (or gone) fails too, so the list only shrinks."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tsto_mdo"
MAX_LINES = 60

# (file under tsto_mdo/, qualified name) -> why it is longer than MAX_LINES
ALLOWED: dict[tuple[str, str], str] = {}


def _functions(tree: ast.AST, prefix: str = ""):
    """(qualified name, lines) of every function under ``tree``: Class.method, outer.inner."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = prefix + node.name
            yield name, node.end_lineno - node.lineno + 1
            yield from _functions(node, name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, prefix + node.name + ".")
        else:
            yield from _functions(node, prefix)


def _sizes() -> dict[tuple[str, str], int]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        for name, lines in _functions(ast.parse(path.read_text(), filename=str(path))):
            out[(rel, name)] = max(lines, out.get((rel, name), 0))
    return out


def test_the_counter_counts_def_to_last_line_of_methods_and_nested_functions():
    source = "class A:\n    @staticmethod\n    def m():\n        def inner():\n            return 1\n\n" \
             "        return inner\n\n\nasync def f():\n    pass\n"
    assert dict(_functions(ast.parse(source))) == {"A.m": 5, "A.m.inner": 2, "f": 2}


def test_every_function_is_at_most_60_lines_or_listed():
    sizes = _sizes()
    long = {key: n for key, n in sizes.items() if n > MAX_LINES}
    unlisted = sorted(f"tsto_mdo/{f} {name}: {n} lines" for (f, name), n in long.items() if (f, name) not in ALLOWED)
    assert not unlisted, f"functions over {MAX_LINES} lines (split them, or list them with a reason): {unlisted}"


def test_every_listed_exception_is_still_long_and_has_a_reason():
    sizes = _sizes()
    stale = sorted(f"tsto_mdo/{f} {name}: {sizes.get((f, name), 'gone')}" for f, name in ALLOWED
                   if sizes.get((f, name), 0) <= MAX_LINES)
    assert not stale, f"listed in ALLOWED but at most {MAX_LINES} lines (take them off the list): {stale}"
    assert all(reason.strip() for reason in ALLOWED.values())
