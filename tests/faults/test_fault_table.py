"""docs/reliability.md's fault table names only tests that exist, and every fault test file is
named by a row (so rows can be appended by any part of the product, and none can go stale)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "reliability.md"
TEST_REF = re.compile(r"^`?(tests/faults/[\w/]+\.py)::(\w+)(\[[^\]]*\])?`?$")


def table_rows(text: str) -> list[list[str]]:
    """Body rows of every Markdown table whose header ends with a 'Test' column."""
    rows, in_table = [], False
    for line in text.splitlines():
        if not line.startswith("|"):
            in_table = False
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not in_table:
            in_table = cells[-1].lower() == "test"
            header = True
            continue
        if header:  # the |---|---| line
            header = False
            continue
        rows.append(cells)
    return rows


def defined_tests(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}


def test_every_row_names_an_existing_test_in_the_fault_suite():
    rows = table_rows(DOC.read_text(encoding="utf-8"))
    assert len(rows) >= 20
    problems = []
    for cells in rows:
        m = TEST_REF.match(cells[-1])
        if len(cells) != 4 or not all(cells) or m is None:
            problems.append(f"malformed row (fault | seen | kept | `tests/faults/<file>::<test>`): {cells}")
            continue
        path = REPO / m.group(1)
        if not path.is_file():
            problems.append(f"{m.group(1)} does not exist (row: {cells[0]})")
        elif m.group(2) not in defined_tests(path):
            problems.append(f"{m.group(1)} has no {m.group(2)} (row: {cells[0]})")
    assert not problems, "\n".join(problems)


def test_every_fault_test_file_is_in_the_table():
    named = {TEST_REF.match(c[-1]).group(1) for c in table_rows(DOC.read_text(encoding="utf-8"))
             if TEST_REF.match(c[-1])}
    here = Path(__file__).resolve().parent
    files = {str(p.relative_to(REPO)) for p in here.glob("test_*.py") if p.name != Path(__file__).name}
    assert not files - named, f"fault tests without a row in docs/reliability.md: {sorted(files - named)}"


def test_the_check_catches_a_row_naming_a_missing_test():
    text = ("| Fault | Seen | Kept | Test |\n|---|---|---|---|\n"
            "| x | y | z | `tests/faults/test_sigkill.py::test_no_such_test` |\n")
    (cells,) = table_rows(text)
    m = TEST_REF.match(cells[-1])
    assert m and m.group(2) not in defined_tests(REPO / m.group(1))
