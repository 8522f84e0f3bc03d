"""CI runs exactly the README's test command, and its steps together select every test once."""

from __future__ import annotations

import itertools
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
    steps = re.findall(r'pytest -m "?([^"&]+?)"?(?: -n| &&|$)', _readme_command())
    assert len(steps) >= 2, steps
    kinds = sorted(set(re.findall(r"\b(?!and\b|or\b|not\b)\w+", " ".join(steps))) - {"slow"})
    for bits in itertools.product((False, True), repeat=len(kinds)):
        marks = dict(zip(kinds, bits))
        for plain_slow in (False, True):  # every kind makes a test slow (tests/conftest.py)
            marks["slow"] = plain_slow or any(bits)
            chosen = [s for s in steps if eval(s, {}, marks)]  # a marker expression is a Python one
            assert len(chosen) == 1, (marks, chosen)
