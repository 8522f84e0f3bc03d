"""CI runs exactly the README's test command, and its steps together select every test once."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _readme_command() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    found = re.findall(r"^    \./scripts/setup && (\.venv/bin/python -m pytest .+)$", text, re.M)
    assert len(found) == 1, found
    return found[0]


def test_ci_runs_the_readme_test_command():
    lines = [line for line in (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
             if "pytest" in line and not line.startswith("#")]
    assert lines == [_readme_command()]


def test_the_steps_select_every_test_once():
    # each step's -m expression, evaluated for the four kinds of test there are
    steps = re.findall(r'pytest -m "?([^"&]+?)"?(?: -n| &&|$)', _readme_command())
    assert len(steps) >= 2, steps
    for slow in (False, True):
        for packaging in (False, True):
            if packaging and not slow:
                continue  # the packaging marker makes a test slow (tests/conftest.py)
            chosen = [s for s in steps if eval(s, {}, {"slow": slow, "packaging": packaging})]  # noqa: S307
            assert len(chosen) == 1, (steps, slow, packaging, chosen)
