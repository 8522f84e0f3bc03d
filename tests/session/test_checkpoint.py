"""Checkpoints are data only (planted payloads: tests/faults/test_session_folders.py); a damaged
last checkpoint falls back to the previous intact one and its trials are run again."""

from __future__ import annotations

import csv
import io

import pytest

from robopatient import cli
from robopatient.session import checkpoint, logs

CONFIG = """[session]
voices = ["male"]
familiarisation_trials = 0
trials_per_voice = 4
break_after_trial = 0
[learning]
agent = "interactive"
"""
COMPARED = ("seq", "trial", "target_n", "track", "action", "amplitude", "pitch", "answer", "reward")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ckpt")
    config = tmp / "c.toml"
    config.write_text(CONFIG)
    out = io.StringIO()
    import contextlib
    with contextlib.redirect_stdout(out):
        assert cli.main(["session", "run", "--config", str(config), "--autopilot", "parametric",
                         "--participant", "P1", "--fast", "--quiet", "--out", str(tmp / "o")]) == 0
    return out.getvalue().splitlines()[0].split(" ", 1)[1]


@pytest.fixture
def folder(finished, tmp_path):
    import shutil
    return shutil.copytree(finished, tmp_path / "session")


def rows(folder):
    with open(folder / logs.TRIALS, newline="") as f:
        return [{c: r[c] for c in COMPARED} for r in csv.DictReader(f)]


def last_checkpoint(folder):
    return folder / logs.read_trials(folder).rows[-1]["checkpoint"]


def test_checkpoints_are_data_only_and_round_trip(folder):
    state = checkpoint.load(last_checkpoint(folder))
    assert state["format"] == 2 and set(state["agents"]) == {"male"}
    assert (folder / "checkpoints" / "start.ckpt").is_file()
    assert not list(folder.rglob("*.pkl"))


@pytest.mark.parametrize("damage", ["zeros", "truncated"])
def test_a_damaged_last_checkpoint_falls_back_and_the_trial_is_run_again(folder, capsys, damage):
    original = rows(folder)
    path = last_checkpoint(folder)
    data = path.read_bytes()
    path.write_bytes(bytes(len(data)) if damage == "zeros" else data[: len(data) // 2])
    point = logs.recover(folder)
    assert point.next_position == (3, 1) and len(point.rows) == 3
    assert any(p.endswith("trials-rows.csv") for p in point.discarded)
    assert any(p.endswith("checkpoints-004-1.ckpt") for p in point.discarded)
    moved = next(folder / p for p in point.discarded if p.endswith("trials-rows.csv"))
    assert moved.read_text().count("\n") == 2  # the header and the one row after the intact checkpoint
    logs.lock.release(folder)
    assert cli.main(["session", "resume", str(folder), "--quiet"]) == 0
    assert "END end completed=4/4" in capsys.readouterr().out
    assert rows(folder) == original  # the same decisions and answers as before the damage


def test_every_checkpoint_damaged_down_to_the_start_is_an_error(folder):
    for p in (folder / "checkpoints").glob("*.ckpt"):
        p.write_bytes(b"\0" * 64)
    with pytest.raises(logs.SessionLogError, match="start.ckpt: damaged checkpoint"):
        logs.recover(folder)
