"""Folders a stranger could hand over: planted links, FIFOs and malformed exam.json files in a
data folder. Recovery never writes through a link (the outside files stay byte-identical), never
blocks on a FIFO, never stops on one bad folder (it is reported and left as it is), and judges a
writer's liveness by pid, host, boot and start time rather than by pid alone."""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from robopatient.session import logs
from robopatient.teaching import exam_log

TORN_SAMPLES = exam_log.SAMPLES_HEADER + "1,0.0,0.0,0,0,0,0,0,0,0,examining\n2,0.001,0.0"


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _exam(data_dir: Path, name: str, meta: dict | str | bytes | None = None, samples: str = TORN_SAMPLES) -> Path:
    """An exam folder cut off by a crash (no debrief), written as the program writes one."""
    folder = data_dir / name
    folder.mkdir(parents=True)
    if meta is None:
        meta = {"schema": exam_log.SCHEMA, "pid": _dead_pid(), "trainee": "t", "mode": "practice",
                "case": {"name": "appendicitis"}, "created": "2026-01-01T10:00:00"}
    raw = meta if isinstance(meta, (str, bytes)) else json.dumps(meta)
    (folder / exam_log.META).write_bytes(raw.encode() if isinstance(raw, str) else raw)
    (folder / exam_log.SAMPLES).write_text(samples)
    return folder


def _outside(tmp_path: Path) -> dict[str, bytes]:
    out = tmp_path / "outside"
    out.mkdir(exist_ok=True)
    (out / "victim.txt").write_bytes(b"precious\nno newline at the end")
    (out / "other.txt").write_bytes(b"also precious\n")
    return {p.name: p.read_bytes() for p in out.iterdir()}


def _unchanged(tmp_path: Path, before: dict[str, bytes]) -> None:
    assert {p.name: p.read_bytes() for p in (tmp_path / "outside").iterdir()} == before


@pytest.mark.parametrize("planted", [exam_log.SAMPLES, exam_log.TORN])
def test_links_planted_in_an_exam_folder_leave_outside_files_byte_identical(tmp_path, planted):
    before = _outside(tmp_path)
    data = tmp_path / "exams"
    folder = _exam(data, "x_appendicitis_20260101-100000")
    (folder / planted).unlink(missing_ok=True)
    (folder / planted).symlink_to(tmp_path / "outside" / "victim.txt")
    good = _exam(data, "y_appendicitis_20260101-100001")
    skipped: list[str] = []
    marked = exam_log.recover_exams(data, skipped)
    _unchanged(tmp_path, before)
    assert marked == [good]  # the sound exam beside it is still marked
    assert len(skipped) == 1 and str(folder / planted) in skipped[0] and "symbolic link" in skipped[0]
    assert not (folder / exam_log.INTERRUPTED).exists()


@pytest.mark.parametrize("meta, words", [
    ('{"schema": "robopatient.exam/1", "pid": 1e999, "case": {"name": "a"}}', "pid"),
    ('{"schema": "robopatient.exam/1", "pid": ' + str(10 ** 30) + ', "case": {"name": "a"}}', "pid"),
    ('{"schema": "robopatient.exam/1", "pid": 12, "case": "x"}', "case"),
    ('{"schema": "robopatient.exam/1", "pid": 12, "case": {"name": "a"}, "writer": "me"}', "writer"),
    ('{"schema": "robopatient.exam/1", "pid": 12, "x": ' + "[" * 100_000 + "]" * 100_000 + "}", "nested"),
    (b'{"schema": "robopatient.exam/1", "trainee": "\xff"}', "UTF-8"),
])
def test_one_malformed_exam_folder_is_reported_and_skipped(tmp_path, meta, words):
    data = tmp_path / "exams"
    bad = _exam(data, "bad_x_20260101-100000", meta)
    good = _exam(data, "good_x_20260101-100001")
    skipped: list[str] = []
    assert exam_log.recover_exams(data, skipped) == [good]
    assert len(skipped) == 1 and str(bad / exam_log.META) in skipped[0] and words in skipped[0], skipped
    listing = exam_log.list_exams(data, recover=False)
    assert [r["folder"] for r in listing] == [str(good)]  # the instructor's table still comes up


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this OS")
def test_a_fifo_as_samples_never_blocks_recovery(tmp_path):
    data = tmp_path / "exams"
    folder = _exam(data, "f_appendicitis_20260101-100000")
    (folder / exam_log.SAMPLES).unlink()
    os.mkfifo(folder / exam_log.SAMPLES)
    skipped: list[str] = []
    worker = threading.Thread(target=exam_log.recover_exams, args=(data, skipped), daemon=True)
    worker.start()
    worker.join(10)
    if worker.is_alive():  # unblock the reader before failing
        fd = os.open(folder / exam_log.SAMPLES, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        worker.join(5)
        pytest.fail("recovery blocked on a FIFO")
    assert len(skipped) == 1 and "not a regular file" in skipped[0]


def test_liveness_is_judged_by_pid_host_and_start_time_not_pid_alone(tmp_path):
    data = tmp_path / "exams"
    stranger = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        import psutil
        mine = exam_log.writer_identity()["writer"]
        reused = {"schema": exam_log.SCHEMA, "pid": stranger.pid, "case": {"name": "a"},
                  "writer": {**mine, "started": psutil.Process(stranger.pid).create_time() - 3600}}
        pid_reused = _exam(data, "a_reused_20260101-100000", reused)
        elsewhere = _exam(data, "b_elsewhere_20260101-100000", {
            "schema": exam_log.SCHEMA, "pid": _dead_pid(), "case": {"name": "a"},
            "writer": {**mine, "host": platform.node() + "-other"}})
        running = _exam(data, "c_running_20260101-100000", {
            "schema": exam_log.SCHEMA, "pid": stranger.pid, "case": {"name": "a"},
            "writer": {**mine, "started": psutil.Process(stranger.pid).create_time()}})
        skipped: list[str] = []
        marked = exam_log.recover_exams(data, skipped)
    finally:
        stranger.kill()
        stranger.wait()
    assert marked == [pid_reused] and not skipped  # a live, unrelated process with that pid
    assert exam_log.exam_status(elsewhere) == "running"  # another host's exam is that host's to judge
    assert exam_log.exam_status(running) == "running"


def test_teach_run_starts_beside_hostile_exam_folders(tmp_path, faults):
    """What the kiosk does at start (recovery of the data folder), through `teach run`."""
    before = _outside(tmp_path)
    data = tmp_path / "exams"
    linked = _exam(data, "l_appendicitis_20260101-100000")
    (linked / exam_log.SAMPLES).unlink()
    (linked / exam_log.SAMPLES).symlink_to(tmp_path / "outside" / "victim.txt")
    _exam(data, "p_appendicitis_20260101-100000", '{"schema": "robopatient.exam/1", "pid": 1e999}')
    if hasattr(os, "mkfifo"):
        fifo = _exam(data, "f_appendicitis_20260101-100000")
        (fifo / exam_log.SAMPLES).unlink()
        os.mkfifo(fifo / exam_log.SAMPLES)
    t0 = time.monotonic()
    res = faults.robopatient("teach", "run", "--case", "appendicitis", "--trainee", "systematic", "--fast",
                             "--out", data, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("EXAM ") and "Traceback" not in res.stderr
    assert res.stderr.count("warning: exam folder skipped") == (3 if hasattr(os, "mkfifo") else 2), res.stderr
    assert time.monotonic() - t0 < 110
    _unchanged(tmp_path, before)


# --------------------------------------------------------------------------- session folders


def _plant(folder: Path, name: str, target: Path) -> None:
    p = folder / name
    if p.is_dir():
        shutil.copytree(p, target, dirs_exist_ok=True)
        shutil.rmtree(p)
    elif p.exists():
        p.unlink()
    p.symlink_to(target)


@pytest.mark.parametrize("planted", [logs.FOLDER_LOCK.owner, logs.EVENTS, logs.SAMPLES_DIR, logs.DISCARDED_DIR])
def test_links_planted_in_a_session_folder_leave_outside_files_byte_identical(session_copy, tmp_path, faults,
                                                                                planted):
    outside = tmp_path / "outside"
    before = _outside(tmp_path)
    (session_copy / logs.SAMPLES_DIR / "999-1.csv").write_bytes(b"a leftover the resume moves away\n")
    if planted in (logs.SAMPLES_DIR, logs.DISCARDED_DIR):
        target = outside / planted
        (session_copy / logs.DISCARDED_DIR).mkdir(exist_ok=True)
        _plant(session_copy, planted, target)
        snapshot = {p.name: p.read_bytes() for p in target.iterdir()}
    else:  # victim.txt ends in a torn line: what recovery cuts off an event log
        _plant(session_copy, planted, outside / "victim.txt")
    res = faults.robopatient("session", "resume", session_copy, "--quiet")
    assert "Traceback" not in res.stderr
    assert {p.name: p.read_bytes() for p in outside.iterdir() if p.is_file()} == before
    if planted in (logs.SAMPLES_DIR, logs.DISCARDED_DIR):
        assert {p.name: p.read_bytes() for p in (outside / planted).iterdir()} == snapshot
    if planted != logs.FOLDER_LOCK.owner:  # a link there is refused, naming it
        assert res.returncode == 2 and str(session_copy / planted) in res.stderr, res.stderr


def _cut_and_edit_checkpoint(folder: Path, edit) -> Path:
    """The session as a crash after its 3rd trial leaves it, with that trial's checkpoint edited."""
    from robopatient.session import checkpoint
    data = (folder / logs.TRIALS).read_bytes().splitlines(keepends=True)
    (folder / logs.TRIALS).write_bytes(b"".join(data[:4]))
    last = folder / logs.read_trials(folder).rows[-1]["checkpoint"]
    state = checkpoint.load(last)
    edit(state)
    last.write_bytes(checkpoint.dumps(state))
    return last


def _edit_agent(state: dict, voice: str, edit) -> None:
    from robopatient.session import checkpoint
    agent = state["agents"][voice]
    agent = checkpoint.loads(agent) if isinstance(agent, bytes) else agent  # agents are stored packed
    edit(agent)
    state["agents"][voice] = checkpoint.dumps(agent)


@pytest.mark.parametrize("edit, words", [
    (lambda s: s["agents"].pop("male"), "no entry 'male'"),
    (lambda s: s["stop_rules"]["male"].update(window=-4), "window"),
    (lambda s: _edit_agent(s, "male", lambda a: a.update(alpha=a["alpha"][:3])), "posteriors"),
], ids=["voice-missing", "bad-stop-rule", "wrong-shape-state"])
def test_a_checkpoint_that_does_not_fit_the_session_is_refused_naming_it(session_copy, faults, edit, words):
    last = _cut_and_edit_checkpoint(session_copy, edit)
    committed = (session_copy / logs.TRIALS).read_bytes(), last.read_bytes()
    res = faults.robopatient("session", "resume", session_copy, "--quiet")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.count("\n") == 1 and str(last) in res.stderr and words in res.stderr, res.stderr
    assert ((session_copy / logs.TRIALS).read_bytes(), last.read_bytes()) == committed
    assert not any(r["run"] == "2" for r in logs.read_trials(session_copy).rows)  # no trial was run
