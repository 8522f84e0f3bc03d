"""SIGKILL of a study session at random moments, then `session resume`: nothing committed changes,
no trial is lost or doubled, and the decisions are those of an uninterrupted run."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from robopatient.config import LearningConfig
from robopatient.learning.prior import Member, build_prior, save_prior
from robopatient.session import logs

CONFIG = """[session]
voices = ["male", "female"]
familiarisation_trials = 1
trials_per_voice = 6
block_size = 3
break_after_trial = 0
[learning]
agent = "interactive"
"""
KILLS = 8
_C = LearningConfig()
GRID = ((5.0, 10.0, 15.0, 20.0), tuple(_C.amplitudes), tuple(_C.pitches))
COMPARED = ("seq", "voice", "trial", "target_n", "track", "action", "amplitude", "pitch", "answer")


def _committed(folder) -> bytes:
    data = (folder / logs.TRIALS).read_bytes()
    return data[: data.rfind(b"\n") + 1]


def _n_rows(folder) -> int:
    try:
        return len(logs.read_trials(folder).rows)
    except logs.SessionLogError:
        return 0


@pytest.mark.crash
def test_sigkill_at_random_moments_loses_and_changes_nothing(faults, tmp_path):
    config = tmp_path / "c.toml"
    config.write_text(CONFIG)
    _kill_and_resume(faults, tmp_path, config, KILLS)


@pytest.mark.crash
def test_a_session_started_from_a_population_prior_resumes_with_the_same_decisions(faults, tmp_path):
    """The resumed agents are built without the prior file; their checkpoints carry what it gave."""
    prior = build_prior([_member("A", 1), _member("B", 2)], GRID)
    save_prior(prior, tmp_path / "prior.json")
    config = tmp_path / "c.toml"
    config.write_text(CONFIG + f'prior = "{tmp_path / "prior.json"}"\n')
    _kill_and_resume(faults, tmp_path, config, 3)


@pytest.mark.crash
def test_a_bayes_session_resumes_with_the_same_decisions(faults, tmp_path):
    """12 trials per voice: past the bayes agent's first 4 answers (covering the levels), into
    Bayes-UCB on its posterior; started from a population prior, which sets its prior sds."""
    save_prior(build_prior([_member("A", 1), _member("B", 2)], GRID), tmp_path / "prior.json")
    config = tmp_path / "c.toml"
    config.write_text(CONFIG.replace('agent = "interactive"', 'agent = "bayes"')
                      .replace("trials_per_voice = 6", "trials_per_voice = 12")
                      + f'prior = "{tmp_path / "prior.json"}"\n')
    _kill_and_resume(faults, tmp_path, config, 5)


def _member(person: str, best_amp: int) -> Member:
    table = np.full((4, 4, 4), 0.3)
    table[:, best_amp, :] = 0.8
    return Member(person, "male", (f"{person}_male",), None, table)


def _kill_and_resume(faults, tmp_path: Path, config: Path, n_kills: int) -> None:
    rng = random.Random(7)
    ref, ref_folder = faults.run_fast(config, tmp_path / "reference")
    assert ref.returncode == 0, ref.stderr
    common = [sys.executable, "-m", "robopatient", "session"]
    proc = subprocess.Popen(common + ["run", "--config", str(config), "--autopilot", "parametric",
                                      "--participant", "P1", "--fast", "--quiet", "--out", str(tmp_path / "k")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    folder = None
    seen = b""
    kills = 0
    while kills < n_kills:
        if folder is None:
            line = proc.stdout.readline()
            assert line.startswith("SESSION "), (line, proc.stderr.read())
            folder = Path(line.split(" ", 1)[1].strip())
        # a random moment: while importing or recovering, or after 0-2 more committed trials
        if rng.random() < 0.3:
            time.sleep(rng.uniform(0.05, 1.2))
        else:
            target, deadline = _n_rows(folder) + rng.randint(0, 2), time.monotonic() + 60
            while proc.poll() is None and _n_rows(folder) < target and time.monotonic() < deadline:
                time.sleep(0.005)
            time.sleep(rng.uniform(0.0, 0.05))
        if proc.poll() is not None:
            break
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        kills += 1
        now = _committed(folder)
        assert now.startswith(seen)  # what was committed never changes
        seen = now
        proc = subprocess.Popen(common + ["resume", str(folder), "--quiet"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    assert kills >= min(4, n_kills), f"the session ended after {kills} kills"
    rows = logs.read_trials(folder).rows
    meta = logs.read_meta(folder)
    assert logs.check_rows(folder, rows, meta["plan"]) is None  # complete, every file intact
    assert [int(r["seq"]) for r in rows] == list(range(1, len(meta["plan"]) + 1))  # none lost, none twice
    ref_rows = logs.read_trials(ref_folder).rows
    assert [[r[c] for c in COMPARED] for r in rows] == [[r[c] for c in COMPARED] for r in ref_rows]
