"""The documentation is self-contained: docstrings and comments cite what is in the
repository (docs/, reports/, the code) or public, never a design-notes file, an issue
tracker or a folder outside the project; every docs/ file they cite exists; and the two
contract pages list every case key and every summary key the code has."""
from __future__ import annotations

import ast
import dataclasses
import io
import re
import sys
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from contract import CONTRACT_2  # noqa: E402

SCANNED = ("tsto_mdo", "tests", "benchmarks", "cases")
# citations of what users do not have. Spelled in pieces so that this file does not match
FORBIDDEN = {
    "the design notes": re.compile("DESIGN" + r"\.md|\bDESIGN '"),
    "their contract numbers": re.compile(r"\bContract [12]\b"),
    "an issue number": re.compile(r"\b[Ii]ssues?[ -]#?\d|\b[Ii]ssue-\d"),
    "a GitHub-style number": re.compile(r"(?<![\w&])#\d{1,4}\b"),
    "a folder outside the project": re.compile(r"\.\./" + "shared|\\bshared/" + "reference"),
}
DOCS_PATH = re.compile(r"\bdocs/[\w./-]+\.md\b")


def _python_text(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every comment and docstring of a Python file."""
    source = path.read_text()
    out = [(tok.start[0], tok.string) for tok in tokenize.generate_tokens(io.StringIO(source).readline)
           if tok.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                line = node.body[0].lineno
                out.extend((line + i, text) for i, text in enumerate(doc.splitlines()))
    return out


def _texts():
    """(file, line, text) of the prose of every scanned file: comments and docstrings of
    Python files, the whole of case files and Markdown (their prose is all there is)."""
    files = [p for d in SCANNED for p in sorted((ROOT / d).rglob("*")) if p.suffix in (".py", ".toml", ".md")]
    files += [ROOT / "README.md", ROOT / "Makefile"] + sorted((ROOT / "docs").glob("*.md"))
    for path in files:
        if path == Path(__file__).resolve():
            continue
        rel = path.relative_to(ROOT).as_posix()
        if path.suffix == ".py":
            for line, text in _python_text(path):
                yield rel, line, text
        else:
            for line, text in enumerate(path.read_text().splitlines(), 1):
                yield rel, line, text


def test_no_citation_of_what_users_do_not_have():
    hits = [f"{rel}:{line}: {what}: {text.strip()[:90]}"
            for rel, line, text in _texts()
            for what, pattern in FORBIDDEN.items() if pattern.search(text)]
    assert not hits, "cited but not in the repository:\n" + "\n".join(hits)


def test_the_patterns_catch_what_they_are_for():
    examples = {"the design notes": "see DESIGN" + ".md", "their contract numbers": "Contract 2 keys",
                "an issue number": "(issue 12)", "a GitHub-style number": "fixed in #14",
                "a folder outside the project": "../" + "shared/reference/thesis.md"}
    for what, text in examples.items():
        assert FORBIDDEN[what].search(text), what
    for fine in ("# 12 deg", "color '#1f77b4'", "issues a warning", "Eq. 2.45", "Table 4.1"):
        assert not any(p.search(fine) for p in FORBIDDEN.values()), fine


def test_every_cited_docs_file_exists():
    cited = {(m.group(0), rel) for rel, _, text in _texts() for m in DOCS_PATH.finditer(text)}
    assert cited, "the code cites no docs/ page"
    missing = sorted(f"{rel}: {path}" for path, rel in cited if not (ROOT / path).is_file())
    assert not missing, "\n".join(missing)
    # and the pages' own links to each other
    for page in (ROOT / "docs").glob("*.md"):
        for link in re.findall(r"\]\(([\w./-]+\.md)\)", page.read_text()):
            assert (page.parent / link).is_file(), f"{page.name} links to {link}"


def _rows(text: str) -> dict[str, list[str]]:
    """docs/case_file.md: key path (items without [i]) -> its row's cells (key, type,
    default, allowed, meaning), split at the unescaped ``|``."""
    out, current = {}, None
    for line in text.splitlines():
        m = re.match(r"#### `\[\[?([\w.]+)\]\]?`", line)
        if m:
            current = m.group(1)
        elif current is not None and line.startswith("| `"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            out[f"{current}.{cells[0].strip('`')}"] = cells
    return out


def test_case_file_page_lists_every_key():
    from tsto_mdo.case import CaseConfig
    from tsto_mdo.names import schema_keys
    rows = _rows((ROOT / "docs" / "case_file.md").read_text())
    missing = [key for key in schema_keys(CaseConfig) if key.replace("[i]", "") not in rows]
    assert not missing, "keys of tsto_mdo/case.py not in docs/case_file.md: " + ", ".join(missing)


def test_case_file_meanings_are_the_registry_descriptions():
    from tsto_mdo.registry import CASE
    meanings = {key: cells[4].replace("\\|", "|")
                for key, cells in _rows((ROOT / "docs" / "case_file.md").read_text()).items()}
    assert len(meanings) == len(CASE)
    differ = [f"{q.key}: page {meanings.get(q.key.replace('[i]', ''))!r}, registry {q.description!r}"
              for q in CASE if meanings.get(q.key.replace("[i]", "")) != q.description]
    assert not differ, "docs/case_file.md meaning cells differ from tsto_mdo/case.py's spec(doc=...):\n" + \
        "\n".join(differ)


def _sections(text: str) -> dict[str, str]:
    """docs/summary_json.md: top-level key -> the text of its section."""
    parts = re.split(r"^## `(\w+)`.*$", text, flags=re.M)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts) - 1, 2)}


@pytest.mark.parametrize("source", ["contract", "model"])
def test_summary_page_lists_every_key(source):
    from tsto_mdo.groups.vehicle import VEHICLE_KEYS
    from tsto_mdo.reporting.mission_summary import FLIGHT_KEYS
    text = (ROOT / "docs" / "summary_json.md").read_text()
    sections = _sections(text)
    keys = ([f"{s}.{k}" for s, ks in CONTRACT_2.items() for k in ks] if source == "contract"
            else list(VEHICLE_KEYS + FLIGHT_KEYS))
    missing = []
    for key in keys:
        section, *rest = key.split(".")
        body = sections.get(section, "")
        if not all(f"`{part}`" in body for part in rest):
            missing.append(key)
    assert not missing, "summary keys not in docs/summary_json.md: " + ", ".join(missing)
    top = text.split("## `first_stage`")[0]
    for section in CONTRACT_2:
        assert f"| `{section}` | C |" in top, section


def _interval(meta: dict) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    return f"{'(' if meta.get('lo_open') else '['}{lo}, {hi}]"


def test_case_file_numbers_are_the_schema_defaults_and_ranges():
    """The page's default and allowed cells of every number key are the schema's (a page
    written by hand once said trajectory.rtol = 1e-7 after the default became 1e-9)."""
    from tsto_mdo.case import CaseConfig, type_hints
    from tsto_mdo.names import schema_keys
    rows = _rows((ROOT / "docs" / "case_file.md").read_text())
    differ = []
    for key in schema_keys(CaseConfig):
        path = key.replace("[i]", "")
        cls, leaf = _section(CaseConfig, path), path.rpartition(".")[2]
        f = next(f for f in dataclasses.fields(cls) if f.name == leaf)
        if type_hints(cls)[leaf] not in (int, float):
            continue
        page_default, page_allowed = rows[path][2:4]
        if f.default is not dataclasses.MISSING and float(page_default) != f.default:
            differ.append(f"{path}: default {page_default} on the page, {f.default} in the schema")
        if f.metadata.get("lo") is not None and f.metadata.get("hi") is not None \
                and page_allowed != _interval(f.metadata):
            differ.append(f"{path}: allowed {page_allowed} on the page, {_interval(f.metadata)} in the schema")
    assert not differ, "\n".join(differ)


def _section(cls, path: str):
    """The schema dataclass holding key ``path`` (``trajectory.reentry.max_aoa_deg`` -> Reentry)."""
    import typing
    from tsto_mdo.case import type_hints
    for name in path.split(".")[:-1]:
        hint = type_hints(cls)[name]
        cls = typing.get_args(hint)[0] if typing.get_origin(hint) is tuple else hint
    return cls
