"""Crash test: a kiosk-like process runs exams back to back and is killed with SIGKILL at random
moments; every finished exam stays intact and unchanged, the exam cut short is marked
interrupted at the next start with all its fsync'd samples kept, and nothing is silently lost."""

from __future__ import annotations

import hashlib
import json
import random
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robopatient.teaching import exam_log

KILLS = 6
# Exams back to back on the emulator's virtual clock, slowed to ~2 s of wall time each so that
# kills land inside exams, as in a kiosk.
DRIVER = r"""
import dataclasses, sys, time
from robopatient.audio.player import open_player
from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.teaching.abdomen import AbdomenMap
from robopatient.teaching.cases import resolve_case
from robopatient.teaching.create import new_exam
from robopatient.teaching.scripted_trainee import make_trainee

out, run = sys.argv[1], int(sys.argv[2])
config = Config()
player = open_player(dataclasses.replace(config.audio, backend="none"))
amap = AbdomenMap.from_config(config.teaching.abdomen)
for k in range(100):
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    case = resolve_case(("appendicitis", "normal", "cholecystitis")[k % 3])
    trainee = make_trainee(("systematic", "careless")[k % 2], case, amap)
    engine = new_exam(config, source, case, player=player, clock=clock, data_dir=out, trainee_id=f"R{run}-{k}")
    print("EXAM", engine.folder, flush=True)
    while engine.step():
        trainee.poll(engine)
        clock.advance(config.teaching.virtual_step_s)
        time.sleep(0.002)
    engine.close()
    source.close()
    print("DONE", engine.folder, engine.debrief.score, flush=True)
"""


def lines_until(proc: subprocess.Popen, n_done: int, timeout: float = 120.0) -> list[str]:
    out, done = [], 0
    deadline = time.monotonic() + timeout
    while done < n_done and time.monotonic() < deadline and proc.poll() is None:
        ready, _, _ = select.select([proc.stdout], [], [], 0.05)
        if ready:
            line = proc.stdout.readline()
            out.append(line.strip())
            done += line.startswith("DONE ")
    return out


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.crash
def test_sigkill_during_exams_loses_nothing_committed(tmp_path: Path):
    rng = random.Random(7)
    out = tmp_path / "exams"
    finished: dict[Path, str] = {}  # folder -> digest of debrief.json
    interrupted: set[Path] = set()
    for run in range(KILLS):
        proc = subprocess.Popen([sys.executable, "-c", DRIVER, str(out), str(run)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, bufsize=1)
        lines = lines_until(proc, rng.randint(0, 1))
        # then a random moment inside the next exam
        while proc.poll() is None:
            ready, _, _ = select.select([proc.stdout], [], [], 0.05)
            if ready:
                lines.append(proc.stdout.readline().strip())
                if lines[-1].startswith("EXAM "):
                    break
        time.sleep(rng.uniform(0.1, 1.0))
        assert proc.poll() is None, proc.stderr.read()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        lines += proc.stdout.read().splitlines()  # what it printed up to the kill
        proc.stdout.close()
        proc.stderr.close()
        done = {Path(line.split()[1]) for line in lines if line.startswith("DONE ")}
        started = [Path(line.split()[1]) for line in lines if line.startswith("EXAM ")]
        cut = [f for f in started if f not in done]
        assert len(cut) == 1
        cut = cut[0]
        if (cut / exam_log.DEBRIEF).exists():  # killed after its commit, before it said DONE
            done.add(cut)
        else:
            # its samples are whole fsync'd lines, maybe a torn tail
            data = (cut / exam_log.SAMPLES).read_bytes()
            complete_lines = data[: data.rfind(b"\n") + 1].count(b"\n") - 1
        # the next start (listing, or a new exam) marks it; nothing else changes
        rows = {Path(r["folder"]): r for r in exam_log.list_exams(out)}
        if cut not in done:
            assert rows[cut]["status"] == "interrupted"
            mark = json.loads((cut / exam_log.INTERRUPTED).read_text())
            assert mark["samples_kept"] == complete_lines  # every fsync'd sample is kept
            samples = exam_log.read_exam_samples(cut)  # and parses
            assert len(samples["seq"]) == complete_lines
            assert set(samples["phase"]) <= {"examining", "answering"}
            interrupted.add(cut)
        for f in done:
            d = exam_log.load_debrief(f)
            assert d["folder"] == str(f) and 0 <= d["score"] <= 100
            assert len(exam_log.read_exam_samples(f)["seq"]) > 100
            finished[f] = digest(f / exam_log.DEBRIEF)
        for f, h in finished.items():  # finished exams never change afterwards
            assert digest(f / exam_log.DEBRIEF) == h
        assert {r["status"] for f, r in rows.items() if f in finished} <= {"finished"}
    rows = exam_log.list_exams(out)
    assert len(rows) == len(finished) + len(interrupted)
    assert sum(r["status"] == "interrupted" for r in rows) == len(interrupted) >= KILLS // 2
    assert len(finished) >= 2
