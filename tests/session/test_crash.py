"""Crash test: a session subprocess is killed with SIGKILL at random moments, at least 20
times, and resumed each time; afterwards every committed trial is intact, the session has
exactly the planned trials, none twice, and it made the same choices and got the same answers
as the same session run without a crash (same schedule, agents and random streams)."""

from __future__ import annotations

import hashlib
import random
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robopatient.records.samples import read_samples
from robopatient.session import logs

KILLS = 20
CONFIG = """
[session]
familiarisation_trials = 2
trials_per_voice = 40
block_size = 5
break_after_trial = 20
break_s = 3.0
voice_break_s = 5.0
[learning]
agent = "thompson"
"""
COMPARED = ("seq", "attempt", "valid", "voice", "phase", "trial", "block", "target_n", "track", "action",
            "amplitude", "pitch", "probs", "answer", "answer_key", "reward", "stop_met", "flags")


def spawn(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "robopatient", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, bufsize=1)


def wait_for_session_line(proc: subprocess.Popen, timeout: float = 60.0) -> Path | None:
    """The folder from the `SESSION <folder>` line, or None if the process ended first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stdout], [], [], 0.05)
        if ready:
            line = proc.stdout.readline()
            if not line:
                return None
            if line.startswith("SESSION "):
                return Path(line.split(" ", 1)[1].strip())
    raise AssertionError("no SESSION line within a minute")


def n_rows(folder: Path) -> int:
    try:
        return len(logs.read_trials(folder).rows)
    except logs.SessionLogError:  # the resumed process may be rewriting it this instant
        return 0


def wait_for_rows(folder: Path, proc: subprocess.Popen, n: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline and n_rows(folder) < n:
        time.sleep(0.01)


def committed(folder: Path) -> bytes:
    data = (folder / logs.TRIALS).read_bytes()
    return data[: data.rfind(b"\n") + 1]


def digests(folder: Path) -> dict[str, str]:
    return {r["samples"]: hashlib.sha256((folder / r["samples"]).read_bytes()).hexdigest()
            for r in logs.read_trials(folder).rows}


@pytest.mark.crash
def test_sigkill_at_random_moments_then_resume(tmp_path):
    rng = random.Random(20240612)
    config = tmp_path / "crash.toml"
    config.write_text(CONFIG)
    common = ["--config", str(config), "--autopilot", "parametric", "--participant", "P3", "--fast", "--quiet"]
    t_start = time.perf_counter()

    reference = subprocess.run([sys.executable, "-m", "robopatient", "session", "run", *common,
                                "--out", str(tmp_path / "reference")], capture_output=True, text=True,
                               timeout=120)
    assert reference.returncode == 0, reference.stderr
    ref_folder = Path(reference.stdout.splitlines()[0].split(" ", 1)[1])

    proc = spawn(["session", "run", *common, "--out", str(tmp_path / "crashed")])
    folder = wait_for_session_line(proc)
    assert folder is not None, proc.stderr.read()
    kills, in_run, anywhere = 0, 0, 0
    seen_prefix, seen_digests = b"", {}
    while kills < KILLS:
        if kills and rng.random() < 0.25:  # any moment: importing, recovering or running
            time.sleep(rng.uniform(0.05, 1.5))
            anywhere += 1
        else:  # while running: after the (resumed) session printed its folder
            if kills and wait_for_session_line(proc) is None:
                break
            # Random moments measured in progress, not wall time, so that a fast machine cannot
            # finish the session before the 20th kill: 0-2 more committed trials, then a jitter.
            wait_for_rows(folder, proc, n_rows(folder) + rng.randint(0, 2))
            time.sleep(rng.uniform(0.0, 0.08))
            in_run += 1
        if proc.poll() is not None:
            break  # it finished before the kill: the assertions below say so
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        proc.stdout.close()
        proc.stderr.close()
        kills += 1
        # What was committed before the kill never changes afterwards.
        now = committed(folder)
        assert now.startswith(seen_prefix)
        current = digests(folder)
        assert all(current[k] == v for k, v in seen_digests.items())
        seen_prefix, seen_digests = now, current
        proc = spawn(["session", "resume", str(folder), "--quiet"])
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0 and "END " in out, err
    assert kills >= KILLS, f"the session ended after {kills} kills"
    leftovers = sum(p.is_file() for p in (folder / "discarded").rglob("*"))

    rows = logs.read_trials(folder).rows
    meta = logs.read_meta(folder)
    assert [int(r["seq"]) for r in rows] == list(range(1, len(meta["plan"]) + 1)) == \
           [t["seq"] for t in meta["plan"]]
    assert all(r["valid"] == "1" and r["attempt"] == "1" for r in rows)  # none twice, none lost
    assert logs.check_rows(folder, rows, meta["plan"]) is None  # every file of every row intact
    for r in rows:
        assert len(read_samples(folder / r["samples"])["seq"]) == int(r["n_samples"])
    ref_rows = logs.read_trials(ref_folder).rows
    assert [[r[c] for c in COMPARED] for r in rows] == [[r[c] for c in COMPARED] for r in ref_rows]
    runs = {r["run"] for r in rows}
    assert len(runs) >= 10  # the trials really were written by many resumed processes
    print(f"\ncrash test: {kills} SIGKILLs ({in_run} while running, {anywhere} at any moment), "
          f"{len(runs)} runs wrote trials, {leftovers} half-written files moved to discarded/, "
          f"{len(rows)} trials identical to the uninterrupted run; {time.perf_counter() - t_start:.0f} s")
