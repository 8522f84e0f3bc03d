"""Docs that cannot drift: every `robopatient ...` line in the code blocks of README.md, docs/*.md and
the package READMEs names a command of the tree and only options that command has. (Renaming a
command or an option fails this test until the docs follow.) The placeholders of a synopsis
(`[--x ...]`, `a|b`, `FILE...`) end the part that is checked."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from robopatient.cli import COMMANDS, build_parser

REPO = Path(__file__).resolve().parents[2]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), *sorted((REPO / "host").rglob("README.md"))]
COMMAND = re.compile(r"(?:^|[\s(`])(?:\.venv/bin/|\./)?robopatient ((?:[a-z]+)(?: [^`#\n]*)?)")


def documented_lines() -> list[tuple[str, int, str]]:
    """(file, line number, the command after `robopatient`) of each command line in a code block."""
    out = []
    for doc in DOCS:
        in_fence = False
        for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
            if line.lstrip().startswith("```"):
                in_fence = not in_fence
                continue
            if not (in_fence or line.startswith("    ")):
                continue
            for part in re.split(r" && | \| |; ", line.split("  #")[0]):
                m = COMMAND.search(part)
                if m:
                    out.append((str(doc.relative_to(REPO)), n, m.group(1).strip()))
    return out


def check(text: str) -> str | None:
    """Why `robopatient TEXT` does not fit the command tree, or None."""
    try:
        words = shlex.split(text)
    except ValueError:
        words = text.split()
    groups = {w[0] for w in COMMANDS}
    if not words or words[0] not in groups:
        return f"no command {words[:1]}"
    key = tuple(words[:2]) if tuple(words[:2]) in COMMANDS else tuple(words[:1])
    if key not in COMMANDS:
        if "|" in words[1] or words[1].startswith("-"):  # `bench ingest|learn|...`, `teach --help`
            return None if all((words[0], w) in COMMANDS for w in words[1].split("|") if not w.startswith("-")) \
                else f"no command in {words[:2]}"
        return f"no command {' '.join(words[:2])!r}"
    _, leaf, _ = build_parser(key)
    assert leaf is not None
    options = {s for a in leaf._actions for s in a.option_strings}
    for w in words[len(key):]:
        if any(c in w for c in "[]|<>") or w.endswith("...") or w == "...":
            break  # a synopsis' placeholder: the rest is not literal
        if w.startswith("--") and w.split("=")[0] not in options:
            return f"{' '.join(key)} has no option {w}"
    return None


LINES = documented_lines()


def test_the_docs_have_commands_to_check():
    assert len(LINES) > 30 and {f for f, _, _ in LINES} >= {"README.md", "docs/deployment.md"}


@pytest.mark.parametrize("doc, line, text", LINES, ids=[f"{f}:{n}" for f, n, _ in LINES])
def test_a_documented_command_exists_as_written(doc, line, text):
    problem = check(text)
    assert problem is None, f"{doc}:{line}: robopatient {text}: {problem}"


def test_renaming_a_command_or_an_option_is_caught():
    assert check("teach run --case appendicitis --fast --out exams") is None
    assert check("teach exam --case appendicitis") is not None
    assert check("teach run --kase appendicitis") is not None
