"""Docs that cannot drift. Every `robopatient ...` line in the code blocks of README.md, docs/*.md and
the package READMEs names a command of the tree and only options that command has (the
placeholders of a synopsis, `[--x ...]`, `a|b`, `FILE...`, end the part that is checked). And every
block of commands is marked (docs/commands.md, "Commands in the docs"): runnable ones are run in a
fresh folder and what they print is compared, by shape, with the output the doc shows; those that
need hardware are run without it and must refuse in one line, exit 2. Renaming a command or an
option, or changing what a command prints, fails this test until the docs follow."""

from __future__ import annotations

import dataclasses
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from robopatient.cli import COMMANDS, build_parser

REPO = Path(__file__).resolve().parents[2]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), *sorted((REPO / "host").rglob("README.md"))]
COMMAND = re.compile(r"(?:^|[\s(`])(?:\.venv/bin/|\./)?robopatient ((?:[a-z]+)(?: [^`#\n]*)?)")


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


def test_renaming_a_command_or_an_option_is_caught():
    assert check("teach run --case appendicitis --fast --out exams") is None
    assert check("teach exam --case appendicitis") is not None
    assert check("teach run --kase appendicitis") is not None


# --- The blocks are run -------------------------------------------------------------------------
# Every code block of the docs that holds commands says, in an HTML comment on the line before it
# (the convention is in docs/commands.md, "Commands in the docs"), what the test does with it:
#   <!-- run -->                    run each command in a fresh folder (../shared: the study data);
#                                   `$ ` lines are commands, the lines after them the output shown
#   <!-- run; slow; exit 1 -->      ... heavy (marked slow) / the exit status the doc shows
#   <!-- run; fast: A => B -->      ... with A replaced by B (a shorter variant of a long run)
#   <!-- run; with: A => B -->      ... with a placeholder filled in (or a step left out)
#   <!-- needs: display|board|nidaq|sound card -->  run where that hardware is absent: each command
#                                   must refuse in one line naming it, exit 2
#   <!-- long: why -->  <!-- not run: why -->  <!-- synopsis -->   not run (the lines are still
#                                   checked against the command tree above)
# Fenced blocks marked as data (```toml, ```text, ```json) hold no commands.

MARKER = re.compile(r"^\s*<!--\s*(run|needs|long|not run|synopsis)\b:?\s*(.*?)\s*-->\s*$")
DATA_FENCES = {"toml", "text", "json", "csv"}
HARDWARE = {  # what the refusal must name, per kind of hardware
    "display": "display", "board": "board", "nidaq": "NI-DAQ", "sound card": "audio output device"}
PLACEHOLDER = re.compile(r"\[--|\]|<[a-z ]+>|\.\.\.|[A-Z_]{3,}\b(?!=)")


@dataclasses.dataclass
class Block:
    doc: str
    line: int  # of the block's first line
    kind: str | None  # None: no marker
    options: list[str]
    lines: list[str]
    fence: str | None  # the fence's info string, None for an indented block

    @property
    def name(self) -> str:
        return f"{self.doc}:{self.line}"


def code_blocks(doc: Path) -> list[Block]:
    """Fenced and indented code blocks, each with the marker on the line before it."""
    text = doc.read_text(encoding="utf-8").splitlines()
    rel = str(doc.relative_to(REPO))
    blocks: list[Block] = []

    def marker_before(i: int) -> tuple[str | None, list[str]]:
        j = i - 1
        while j >= 0 and not text[j].strip():
            j -= 1
        m = MARKER.match(text[j]) if j >= 0 else None
        if not m:
            return None, []
        return m.group(1), [o.strip() for o in m.group(2).split(";") if o.strip()]

    i = 0
    while i < len(text):
        line = text[i]
        if line.lstrip().startswith("```"):
            indent = len(line) - len(line.lstrip())
            info = line.strip()[3:].strip()
            j = i + 1
            while j < len(text) and not text[j].lstrip().startswith("```"):
                j += 1
            body = [x[indent:] if x[:indent].isspace() else x.lstrip() for x in text[i + 1:j]]
            kind, options = marker_before(i)
            blocks.append(Block(rel, i + 2, kind, options, body, info))
            i = j + 1
            continue
        after_break = i == 0 or not text[i - 1].strip() or MARKER.match(text[i - 1])
        if line.startswith("    ") and line.strip() and after_break:
            j = i
            while j < len(text) and (text[j].startswith("    ") or not text[j].strip()):
                j += 1
            body = [x[4:] for x in text[i:j]]
            while body and not body[-1].strip():
                body.pop()
            kind, options = marker_before(i)
            blocks.append(Block(rel, i + 1, kind, options, body, None))
            i = j
            continue
        i += 1
    return blocks


BLOCKS = [b for doc in DOCS for b in code_blocks(doc) if b.fence not in DATA_FENCES]


def commands_and_output(block: Block) -> list[tuple[str, list[str]]]:
    """(command, the output lines the doc shows for it). Without `$ ` prompts every line is a command
    (its `  # comment` dropped) and no output is shown."""
    if not any(x.startswith("$ ") for x in block.lines):
        return [(x.split("  #")[0].strip(), []) for x in block.lines if x.strip()]
    out: list[tuple[str, list[str]]] = []
    for x in block.lines:
        if x.startswith("$ "):
            out.append((x[2:].split("  #")[0].strip(), []))
        elif out:
            out[-1][1].append(x)
    return out


def documented_lines() -> list[tuple[str, int, str]]:
    """(file, line number, the command after `robopatient`) of each command line in a code block
    (in a block with `$ ` prompts, the prompted lines only)."""
    out = []
    for b in BLOCKS:
        prompted = any(x.startswith("$ ") for x in b.lines)
        for n, line in enumerate(b.lines, b.line):
            if prompted and not line.startswith("$ "):
                continue
            for part in re.split(r" && | \| |; ", line.split("  #")[0]):
                m = COMMAND.search(part)
                if m:
                    out.append((b.doc, n, m.group(1).strip()))
    return out


LINES = documented_lines()


def test_the_docs_have_commands_to_check():
    assert len(LINES) > 30 and {f for f, _, _ in LINES} >= {"README.md", "docs/deployment.md"}


@pytest.mark.parametrize("doc, line, text", LINES, ids=[f"{f}:{n}" for f, n, _ in LINES])
def test_a_documented_command_exists_as_written(doc, line, text):
    problem = check(text)
    assert problem is None, f"{doc}:{line}: robopatient {text}: {problem}"


# A number as printed: thousands grouped or not (331,842 here may be 1,541,947 on a faster machine).
DIGITS = r"-?\d{1,3}(?:,\d{3})+(?:\.\d+)?|-?\d+(?:\.\d+)?"
NUMBER = rf"\s*(?:{DIGITS}|nan|inf)"


def line_pattern(shown: str) -> re.Pattern:
    """A line of shown output as a pattern: numbers (and times, dates, sizes) match any number, a
    path any path, runs of spaces any spacing, `...` anything; the words must be as shown."""
    parts = []
    for token in re.split(r"(\s+)", shown.strip()):
        if token.isspace():
            parts.append(r"\s*")
        elif "/" in token and re.search(r"[A-Za-z]", token):
            parts.append(r"\S+")  # a path: where the reader's files are is theirs
        else:
            for piece in re.split(rf"(\.\.\.|{DIGITS}|\bnan\b)", token):
                if piece == "...":
                    parts.append(".*")
                elif re.fullmatch(rf"{DIGITS}|nan", piece):
                    parts.append(NUMBER)
                else:
                    parts.append(re.escape(piece))
    return re.compile("".join(parts))


def compare(shown: list[str], stdout: str, stderr: str) -> str | None:
    """Why the output does not have the shape the doc shows, or None. Each shown line must match a
    whole line of the output, in order (stdout first, then stderr); unless the doc leaves lines out
    with a `...` line, every line the command printed on stdout must be shown."""
    wanted = [s for s in shown if s.strip()]
    if not wanted:
        return None
    lines = {"stdout": [x.strip() for x in stdout.splitlines() if x.strip()],
             "stderr": [x.strip() for x in stderr.splitlines() if x.strip()]}
    at = {"stdout": 0, "stderr": 0}
    used_out = 0
    for s in wanted:
        if s.strip() == "...":
            continue
        pattern = line_pattern(s)
        for stream in ("stdout", "stderr"):
            found = next((k for k in range(at[stream], len(lines[stream]))
                          if pattern.fullmatch(lines[stream][k])), None)
            if found is not None:
                at[stream] = found + 1
                used_out += stream == "stdout"
                break
        else:
            return f"the doc shows\n    {s.strip()}\nand no line of the output (in order) has that shape"
    if not any(s.strip() == "..." for s in wanted) and used_out < len(lines["stdout"]):
        return (f"the doc shows {used_out} of the {len(lines['stdout'])} lines printed "
                "(a `...` line says where it leaves some out)")
    return None


def option_pairs(block: Block, key: str) -> list[tuple[str, str]]:
    pairs = []
    for o in block.options:
        if o.startswith(key + ":"):
            old, _, new = o[len(key) + 1:].partition("=>")
            pairs.append((old.strip(), new.strip()))
    return pairs


def runnable(block: Block) -> list[tuple[str, list[str]]]:
    """The block's commands as the test runs them: the variants applied, `.venv/bin/robopatient` as
    `robopatient` (on PATH: this checkout's)."""
    out = []
    for command, shown in commands_and_output(block):
        for old, new in option_pairs(block, "fast") + option_pairs(block, "with"):
            command = command.replace(old, new)
        out.append((" ".join(command.replace(".venv/bin/robopatient", "robopatient").split()), shown))
    return out


@pytest.fixture
def doc_folder(tmp_path):
    """A fresh folder to run a block in, `../shared` beside it, `robopatient` on PATH; no display."""
    work = tmp_path / "work"
    work.mkdir()
    shared = Path(os.environ.get("ROBOPATIENT_SHARED", REPO.parent / "shared"))
    if shared.is_dir():
        (tmp_path / "shared").symlink_to(shared.resolve())
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    shim = bin_dir / "robopatient"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m robopatient "$@"\n')
    shim.chmod(0o755)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    env.update(PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}", PYTHONPATH=str(REPO / "host"),
               ROBOPATIENT_SHARED=str(shared))
    return work, env


def _run_shell(command: str, cwd: Path, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=900)


def _params(kind: str) -> list:
    return [pytest.param(b, id=b.name, marks=[pytest.mark.slow] if "slow" in b.options else [])
            for b in BLOCKS if b.kind == kind]


def test_every_command_block_says_whether_it_runs():
    unmarked = [f"{b.name}: {b.lines[0] if b.lines else ''}" for b in BLOCKS if b.kind is None]
    assert not unmarked, "mark each (docs/commands.md, 'Commands in the docs'):\n" + "\n".join(unmarked)
    for b in BLOCKS:
        if b.kind == "needs":
            assert set(b.options[0].split(", ")) <= set(HARDWARE), f"{b.name}: needs what? {b.options}"
        if b.kind in ("long", "not run"):
            assert b.options, f"{b.name}: say why it is not run"


@pytest.mark.parametrize("block", _params("run"))
def test_a_runnable_block_prints_what_the_doc_shows(block, doc_folder):
    work, env = doc_folder
    if "../shared" in "\n".join(block.lines) and not (work.parent / "shared" / "data").is_dir():
        pytest.skip("the shared study data is absent (set ROBOPATIENT_SHARED)")
    status = next((int(o.split()[1]) for o in block.options if o.startswith("exit ")), 0)
    for command, shown in runnable(block):
        assert not PLACEHOLDER.search(command.split("#")[0]), f"{block.name}: fill in `{command}` (with: A => B)"
        done = _run_shell(command, work, env)
        where = f"{block.name}: `{command}` exited {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
        assert done.returncode == status, where
        problem = compare(shown, done.stdout, done.stderr)
        assert problem is None, f"{block.name}: `{command}`: {problem}\n--- printed:\n{done.stdout}\n{done.stderr}"


@pytest.mark.parametrize("block", _params("needs"))
def test_a_command_needing_hardware_refuses_in_one_line_without_it(block, doc_folder):
    work, env = doc_folder
    names = [HARDWARE[h] for h in block.options[0].split(", ")]
    for command, _ in runnable(block):
        assert not PLACEHOLDER.search(command), f"{block.name}: fill in `{command}` (with: A => B)"
        done = _run_shell(command, work, env)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1, f"{block.name}: `{command}`: {done.returncode} {done.stderr}"
        assert lines[0].startswith("robopatient ") and any(n.lower() in lines[0].lower() for n in names), lines[0]


def test_shown_output_is_compared_by_shape():
    p = line_pattern("data folder        PASS    /tmp/bt/data (will be created): writable, 79.5 GB free")
    assert p.fullmatch("data folder        PASS    /tmp/x/y (will be created): writable, 102 GB free")
    assert not p.fullmatch("data folder        FAIL    /tmp/x/y (will be created): writable, 102 GB free")
    assert not p.fullmatch("data folder        PASS    /tmp/x/y: writable, 102 GB free, synced")
    assert line_pattern("EXAM exams/trainee_appendicitis_20261221-214105").fullmatch(
        "EXAM exams/trainee_appendicitis_20270101-000001")
    assert line_pattern("score 100/100").fullmatch("score 68/100") and not line_pattern("PASS").fullmatch("FAIL")
    assert line_pattern("score ... [0.516, 0.567]").fullmatch("score 0.5 [   nan,   nan]")
    rate = line_pattern("pain model: 331,842 frames/s; 119 frames/s")  # a faster machine prints more groups
    assert rate.fullmatch("pain model: 1,541,947 frames/s; 713 frames/s")
    assert rate.fullmatch("pain model: 842 frames/s; 7 frames/s")
    assert not rate.fullmatch("pain model: 1,541,947 frames per s; 713 frames/s")
    shown = ["8 of 8 checks passed or skipped; all good."]
    assert compare(shown, "CHECK RESULT\n8 of 8 checks passed or skipped; all good.\n", "") is not None  # one left out
    assert compare(["...", *shown], "CHECK RESULT\n8 of 8 checks passed or skipped; all good.\n", "") is None
    assert compare(["...", "7 of 7 checks passed or skipped; all bad."], "7 of 7 checks passed or skipped; all good.",
                   "") is not None
