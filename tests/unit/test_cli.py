"""The command tree: every group explains itself, typos get a suggestion, defaults and exit codes are in
`--help`, old option spellings still work, and every command's errors share one prefix."""

from __future__ import annotations

import argparse

import pytest

from robopatient.cli import COMMANDS, GROUPS, Formatter, build_parser, main

LEAVES = sorted(COMMANDS)


@pytest.mark.parametrize("group", sorted({w[0] for w in COMMANDS if len(w) == 2}))
def test_group_help_lists_its_commands(group, capsys):
    assert GROUPS.get(group)  # the line `robopatient --help` shows for it
    assert main([group, "--help"]) == 0
    out = capsys.readouterr().out
    subs = [w[1] for w in COMMANDS if len(w) == 2 and w[0] == group]
    # a name longer than the help column stands on its own line, its help below
    assert subs and all(f"    {s} " in out or f"    {s}\n" in out for s in subs), out
    assert "exit status:" in out


def test_a_group_alone_asks_which_command(capsys):
    assert main(["bench"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("robopatient bench: which command?") and "soak" in err


@pytest.mark.parametrize("argv, suggestion", [
    (["analyse", "x"], "did you mean 'analyze'?"),
    (["sesion", "run"], "did you mean 'session'?"),
    (["bench", "lern"], "did you mean 'bench learn'?"),
    (["teach", "cass"], "did you mean 'teach cases'?"),
])
def test_a_mistyped_command_gets_the_closest(argv, suggestion, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert suggestion in err and err.count("\n") == 1, err


def test_a_mistyped_option_gets_the_closest(capsys):
    assert main(["teach", "run", "--cse", "appendicitis"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == ("robopatient teach run: unrecognized arguments: --cse appendicitis "
                                    "(did you mean --case?)")


def _leaf(words):
    root, leaf, module = build_parser(words)
    assert leaf is not None and module is not None
    return leaf


@pytest.mark.parametrize("words", LEAVES, ids=" ".join)
def test_every_command_shows_its_defaults_and_the_exit_codes(words, capsys):
    leaf = _leaf(words)
    text = leaf.format_help()
    assert "exit status:" in text and all(f"\n  {c} " in text for c in ("0", "1", "2", "3"))
    formatter = Formatter(leaf.prog)
    for action in leaf._actions:
        if action.default not in (None, False, "", [], argparse.SUPPRESS) and action.help != argparse.SUPPRESS \
                and not isinstance(action, argparse._HelpAction):
            assert action.help and "default" in formatter._get_help_string(action).lower(), (words, action.dest)


@pytest.mark.parametrize("words, option, shown", [
    (("bench", "learn"), "--reps", "(default: 200)"),
    (("bench", "soak"), "--minutes", "(default: 20.0)"),
])
def test_defaults_the_issue_named_are_in_help(words, option, shown):
    options = " ".join(_leaf(words).format_help().split("\noptions:", 1)[1].split())
    assert shown in options.split(f"{option} ", 1)[1].split(" --")[0]


@pytest.mark.parametrize("words, new, old, dest, value", [
    (("session", "run"), "--data-dir", "--out", "out", "/tmp/x"),
    (("teach", "run"), "--data-dir", "--out", "out", "/tmp/x"),
    (("bench", "soak"), "--data-dir", "--out", "out", "/tmp/x"),
    (("session", "run"), "--voice", "--voices", "voices", "male,female"),
    (("teach", "profile"), "--voice", "--voices", "voices", "male"),
    (("bench", "learn"), "--agent", "--agents", "agents", "paper,random"),
])
def test_one_name_per_concept_and_the_old_spelling_still_works(words, new, old, dest, value):
    root, _, _ = build_parser(words)
    extra = {("teach", "profile"): ["--from", "s", "--out", "o"], ("bench", "learn"): ["--participants", "p"]}
    base = [*words, *extra.get(words, [])]
    if old == "--out" and words == ("teach", "profile"):
        base = base[:-2]
    a = root.parse_args([*base, new, value])
    b = root.parse_args([*base, old, value])
    assert getattr(a, dest) == getattr(b, dest) == value
    assert "old spelling" in _leaf(words).format_help()


@pytest.mark.parametrize("words", [("monitor",), ("kiosk",), ("selftest",), ("session", "run"), ("teach", "run")])
def test_every_command_offers_the_same_sources(words):
    source = next(a for a in _leaf(words)._actions if a.dest == "source")
    assert tuple(source.choices) == ("serial", "nidaq", "emulator", "replay")


def test_every_command_reading_a_replay_says_the_same_about_its_path(tmp_path):
    from robopatient.sources.replay import trace_files
    helps = {words: next(a.help for a in _leaf(words)._actions if a.dest == "path")
             for words in COMMANDS if any(a.dest == "path" for a in _leaf(words)._actions)}
    assert set(helps) >= {("monitor",), ("selftest",), ("kiosk",), ("teach", "run")}
    assert len(set(helps.values())) == 1, helps
    assert all(w in next(iter(helps.values())) for w in ("file", "folder"))
    exam = tmp_path / "exam"  # and a folder is what it says: an exam folder replays its samples
    exam.mkdir()
    (exam / "samples.csv").write_text("t\n")
    assert trace_files(exam) == [exam / "samples.csv"]


def test_the_teaching_case_drawn_at_random_has_one_name_and_keeps_the_old():
    import random

    from robopatient.teaching.cases import resolve_case, shipped_cases
    names = set(shipped_cases())
    assert resolve_case("surprise", random.Random(1)).name in names
    assert resolve_case("random", random.Random(1)).name == resolve_case("surprise", random.Random(1)).name


@pytest.mark.parametrize("argv, prefix", [
    (["session", "run"], "robopatient session run: "),
    (["session", "run", "--participant", "P1", "--source", "replay"], "robopatient session run: "),
    (["session", "export", "/nonexistent/folder", "--out", "/nonexistent/out"], "robopatient session export: "),
    (["session", "resume", "/nonexistent/folder"], "robopatient session resume: "),
    (["learn", "prior", "--from", "/nonexistent/p", "--out", "/nonexistent/o.json"], "robopatient learn prior: "),
    (["teach", "profile", "--from", "/nonexistent/s", "--out", "/nonexistent/o"], "robopatient teach profile: "),
    (["monitor", "--source", "replay"], "robopatient monitor: "),
    (["emulate", "--rate", "5"], "robopatient emulate: "),
    (["config", "--config", "/nonexistent/c.toml"], "robopatient config: "),
    (["analyze", "/nonexistent/logs", "--out", "/nonexistent/out"], "robopatient analyze: "),
    (["kiosk", "--start"], "robopatient kiosk: "),
    (["bench", "learn", "--participants", "/nonexistent/p"], "robopatient bench learn: "),
    (["teach", "run", "--nope"], "robopatient teach run: "),
])
def test_every_command_reports_an_error_in_one_line_with_one_prefix(argv, prefix, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    last = err.rstrip("\n").splitlines()[-1]
    assert last.startswith(prefix) and "Traceback" not in err, err
    assert ": error:" not in last and not last[len(prefix):].startswith("error")
