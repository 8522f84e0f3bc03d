"""docs/architecture.md shows each state machine's table as the code has it.

The tables are generated from `TABLE.markdown()` of the three machines; this test fails when the
document differs. `ROBOPATIENT_WRITE_DOCS=1 pytest tests/unit/test_architecture_doc.py` rewrites them.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "architecture.md"


def tables() -> dict[str, str]:
    from robopatient.session.machine import TABLE as SESSION
    from robopatient.teaching.machine import TABLE as EXAM
    from robopatient.ui.teach.flow import TABLE as TRAINEE

    return {"session": SESSION.markdown(), "exam": EXAM.markdown(), "trainee": TRAINEE.markdown()}


def _block(name: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- table: {name} -->\n)(.*?)(<!-- end table -->)", re.S)


def test_the_state_tables_in_the_architecture_doc_are_the_code_s():
    text = DOC.read_text(encoding="utf-8")
    fresh = text
    for name, table in tables().items():
        assert _block(name).search(text), f"docs/architecture.md has no `<!-- table: {name} -->` block"
        fresh = _block(name).sub(lambda m, t=table: m.group(1) + "\n" + t + "\n" + m.group(3), fresh)
    if fresh != text and os.environ.get("ROBOPATIENT_WRITE_DOCS"):
        DOC.write_text(fresh, encoding="utf-8")
        return
    assert fresh == text, ("docs/architecture.md's state tables are stale; rewrite them with "
                           "ROBOPATIENT_WRITE_DOCS=1 pytest tests/unit/test_architecture_doc.py")


def test_a_stale_table_is_noticed():
    table = tables()["exam"]
    doc = f"<!-- table: exam -->\n\n{table}\n<!-- end table -->"
    assert _block("exam").search(doc).group(2) == f"\n{table}\n"
    stale = doc.replace("| DEBRIEF |", "| ANSWERING |", 1)
    assert _block("exam").search(stale).group(2) != f"\n{table}\n"


def test_every_module_is_named_in_the_architecture_doc():
    """A module added without a row in docs/architecture.md's tables fails here (commands excepted:
    the Commands table names them by command)."""
    doc = DOC.read_text()
    missing = [str(p.relative_to(REPO / "host")) for p in sorted((REPO / "host" / "robopatient").rglob("*.py"))
               if p.name not in ("__init__.py", "__main__.py") and not p.name.startswith("cli")
               and f"`{p.name}`" not in doc and f"`{p.stem}`" not in doc]
    assert missing == [], f"modules with no row in docs/architecture.md: {missing}"
