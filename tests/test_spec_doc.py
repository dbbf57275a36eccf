"""docs/spec.md is the contract the code cites: its sections exist and it matches the code.

Code comments and ``--help`` texts cite sections as "SPEC 4"; the docs link them as
``spec.md#sec-4`` or "docs/spec.md §4".  Each cited section must exist with its anchor,
and the lists the page spells out (the verifier's rules in order, the statuses, the
instance-file and result fields) must be the ones the code has.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from orderbench.instance import Instance
from orderbench.instance_io import instance_to_dict
from orderbench.solution import SolveRecord, Status
from orderbench.verify import RULES

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "docs" / "spec.md"
SPEC_TEXT = SPEC.read_text(encoding="utf-8")

#: Where sections are cited from.
CITING = ["orderbench", "solvers", "tests", "README.md", "docs", "benchmarks", "examples"]

_CITATION = re.compile(r"SPEC (\d+(?:\.\d+)?)|spec\.md §(\d+(?:\.\d+)?)|spec\.md#sec-(\d+(?:-\d+)?)")
_HEADING = re.compile(r"^(#{2,3}) (\d+(?:\.\d+)?)\.? ", re.MULTILINE)


def _anchors() -> set[str]:
    return set(re.findall(r'<a id="(sec-[\d-]+)"></a>', SPEC_TEXT))


def _cited_sections() -> dict[str, list[str]]:
    """Section number -> the files that cite it."""
    found: dict[str, list[str]] = {}
    for root in CITING:
        base = REPO / root
        files = [base] if base.is_file() else [p for p in base.rglob("*") if p.suffix in (".py", ".md")]
        for path in files:
            if path.name == "test_spec_doc.py":
                continue
            for m in _CITATION.finditer(path.read_text(encoding="utf-8")):
                number = (m.group(1) or m.group(2) or m.group(3).replace("-", ".")).rstrip(".")
                found.setdefault(number, []).append(str(path.relative_to(REPO)))
    return found


def _section(number: str) -> str:
    """The text of section ``number`` (up to the next heading of the same or a higher level)."""
    level = "###" if "." in number else "##"
    start = re.search(rf"\n{level} {re.escape(number)}\.? ", SPEC_TEXT).start()
    stops = [m.start() for m in re.finditer(r"\n#{2,3} \d", SPEC_TEXT) if m.start() > start]
    if level == "##":
        stops = [m.start() for m in re.finditer(r"\n## \d", SPEC_TEXT) if m.start() > start]
    return SPEC_TEXT[start:stops[0] if stops else len(SPEC_TEXT)]


def _table_keys(section: str) -> list[str]:
    """The backticked first cells of a section's tables."""
    return re.findall(r"^\| `([\w-]+)` \|", section, re.MULTILINE)


def test_every_heading_has_its_anchor():
    """Section X.Y is a numbered heading right after ``<a id="sec-X-Y"></a>``."""
    lines = SPEC_TEXT.splitlines()
    headings = [(k, m) for k, line in enumerate(lines) if (m := _HEADING.match(line))]
    assert len(headings) >= 25
    for k, m in headings:
        anchor = "sec-" + m.group(2).replace(".", "-")
        assert lines[k - 1] == f'<a id="{anchor}"></a>', f"heading {lines[k]!r} lacks {anchor}"


def test_every_cited_section_exists():
    """Every "SPEC X" in the code and every spec.md §X / #sec-X link names a real section."""
    cited = _cited_sections()
    assert {"2", "3", "4", "5", "6.1", "6.2", "6.3"} <= set(cited)  # the scan finds them
    anchors = _anchors()
    missing = {n: files[:3] for n, files in cited.items() if "sec-" + n.replace(".", "-") not in anchors}
    assert not missing, f"cited sections missing from docs/spec.md: {missing}"


def test_verifier_rules_are_listed_in_the_order_they_are_checked():
    """§8 lists exactly the verifier's rules, in the order verify() checks them."""
    listed = re.findall(r"^\s*\d+\. `([\w-]+)`", _section("8"), re.MULTILINE)
    assert listed == list(RULES)


def test_every_status_is_specified():
    """The status table of §5.2 has one row per Status, and nothing else."""
    assert _table_keys(_section("5.2")) == [s.value for s in Status]


def test_result_fields_are_the_records_fields():
    """The field table of §5.1 names every field of the solve-result JSON, in its order."""
    assert _table_keys(_section("5.1")) == [f.name for f in dataclasses.fields(SolveRecord)]


@pytest.mark.parametrize("with_optional", [False, True])
def test_instance_fields_are_the_files_fields(with_optional):
    """The field table of §4.1 names every key orderbench writes to an instance file."""
    extra = {"meta": {"family": "x"}, "reference": {"propagation": {"value": 1.0}}} if with_optional else {}
    doc = instance_to_dict(Instance.from_arrays([[0.0, 0.0]], [0.0], name="one", **extra))
    assert set(doc) <= set(_table_keys(_section("4.1")))
    assert set(_table_keys(_section("4.1"))) == {"format", "version", "name", "positions",
                                                 "orientations", "meta", "reference"}
