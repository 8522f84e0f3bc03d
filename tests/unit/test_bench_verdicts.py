"""Benchmarks judge themselves: PASS / FAIL per target, --check turns a miss into exit 1, --json carries
the verdicts."""

from __future__ import annotations

import json

import pytest

from robopatient.cli import COMMANDS, build_parser, main
from robopatient.verdicts import Target, exit_status, judge, lines, passed

BENCHES = sorted(w for w in COMMANDS if w[0] == "bench")


def test_judge_passes_fails_and_skips():
    targets = [Target("a", "<", 1.0, "ms"), Target("b", ">=", 10, "frames/s"), Target("c", "==", 0),
               Target("d", "<=", 5.0)]
    v = judge({"a": 0.5, "b": 3, "c": 0, "d": float("nan")}, targets)
    assert [x["verdict"] for x in v] == ["PASS", "FAIL", "PASS", "SKIP"]
    assert not passed(v) and passed([x for x in v if x["key"] != "b"])
    text = lines(v)
    assert text[1].startswith("FAIL  b") and "(target >= 10frames/s)" not in text[1] and "frames/s" in text[1]
    assert text[-1] == "FAIL: 3 of 4 targets met"


def test_check_decides_the_exit_status():
    missed = judge({"a": 2.0}, [Target("a", "<", 1.0)])
    met = judge({"a": 0.5}, [Target("a", "<", 1.0)])

    class Args:
        check = True
    assert exit_status(missed, Args) == 1 and exit_status(met, Args) == 0
    assert exit_status(missed, object()) == 0  # without --check the verdicts only print


@pytest.mark.parametrize("words", BENCHES, ids=" ".join)
def test_every_bench_offers_check(words):
    _, leaf, module = build_parser(words)
    assert leaf is not None and "--check" in leaf.format_help()
    judged = getattr(module, "JUDGED", None)
    if words[1] not in ("learn", "voices"):  # those two build their targets from what they measured
        assert judged and all(t.why for t in judged), words


def _bench_teach(monkeypatch, capsys, *extra: str, impossible: bool):
    from robopatient.teaching import cli_bench
    if impossible:
        monkeypatch.setattr(cli_bench, "JUDGED", [Target("frame_to_sound_call_ms_median", "<", 0.0, "ms", "none")])
    code = main(["bench", "teach", "--presses", "4", "--block", "2000", "--repeats", "1", *extra])
    return code, capsys.readouterr().out


@pytest.mark.slow
def test_a_missed_target_prints_fail_and_with_check_exits_1(monkeypatch, capsys):
    code, out = _bench_teach(monkeypatch, capsys, impossible=True)
    assert code == 0 and "FAIL  frame_to_sound_call_ms_median" in out and out.rstrip().endswith("0 of 1 targets met")
    code, out = _bench_teach(monkeypatch, capsys, "--check", "--json", impossible=True)
    result = json.loads(out)
    assert code == 1 and result["pass"] is False
    assert result["verdicts"][0]["verdict"] == "FAIL" and result["verdicts"][0]["bound"] == 0.0


def test_the_shipped_targets_are_in_the_json(monkeypatch, capsys):
    code, out = _bench_teach(monkeypatch, capsys, "--json", impossible=False)
    result = json.loads(out)
    keys = {v["key"] for v in result["verdicts"]}
    assert code == 0 and "frame_to_sound_call_ms_median" in keys and len(keys) == 3
    assert all(v["verdict"] in ("PASS", "FAIL") for v in result["verdicts"])
