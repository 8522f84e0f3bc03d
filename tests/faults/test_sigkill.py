"""SIGKILL of a study session at random moments, then `session resume`: nothing committed changes,
no trial is lost or doubled, and the decisions are those of an uninterrupted run."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robopatient.session import logs

CONFIG = """[session]
voices = ["male", "female"]
familiarisation_trials = 1
trials_per_voice = {trials}
block_size = 3
break_after_trial = 0
[learning]
agent = "{agent}"
"""
KILLS = 8
COMPARED = ("seq", "voice", "trial", "target_n", "track", "action", "amplitude", "pitch", "answer")


def _committed(folder) -> bytes:
    data = (folder / logs.TRIALS).read_bytes()
    return data[: data.rfind(b"\n") + 1]


def _n_rows(folder) -> int:
    try:
        return len(logs.read_trials(folder).rows)
    except logs.SessionLogError:
        return 0


# bayes: past its first 8 answers (covering the levels), into Bayes-UCB on the posterior
@pytest.mark.parametrize("agent, trials", [("interactive", 6), ("bayes", 12)])
def test_sigkill_at_random_moments_loses_and_changes_nothing(faults, tmp_path, agent, trials):
    rng = random.Random(7)
    config = tmp_path / "c.toml"
    config.write_text(CONFIG.format(agent=agent, trials=trials))
    ref, ref_folder = faults.run_fast(config, tmp_path / "reference")
    assert ref.returncode == 0, ref.stderr
    common = [sys.executable, "-m", "robopatient", "session"]
    proc = subprocess.Popen(common + ["run", "--config", str(config), "--autopilot", "parametric",
                                      "--participant", "P1", "--fast", "--quiet", "--out", str(tmp_path / "k")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    folder = None
    seen = b""
    kills = 0
    while kills < KILLS:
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
    assert kills >= 4, f"the session ended after {kills} kills"
    rows = logs.read_trials(folder).rows
    meta = logs.read_meta(folder)
    assert logs.check_rows(folder, rows, meta["plan"]) is None  # complete, every file intact
    assert [int(r["seq"]) for r in rows] == list(range(1, len(meta["plan"]) + 1))  # none lost, none twice
    ref_rows = logs.read_trials(ref_folder).rows
    assert [[r[c] for c in COMPARED] for r in rows] == [[r[c] for c in COMPARED] for r in ref_rows]
