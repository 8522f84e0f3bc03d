"""The kiosk stops like a desktop program: Ctrl+C and SIGTERM end it in order (the session's END in
its log, the teaching exam's abort and its interrupted mark, exit 130, no traceback, no Qt painting
warnings), on a real X server (Xvfb, the xcb plugin the kiosk PCs use); and one kiosk per data folder."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest


def _kiosk(*args, env: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "robopatient", "kiosk", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


@pytest.fixture
def xvfb():
    """A private X server; its environment for the kiosk (the xcb plugin, as on a kiosk PC)."""
    if shutil.which("Xvfb") is None:
        pytest.skip("missing tool: Xvfb is not installed (apt-get install xvfb)")
    for number in range(91, 120):
        if not Path(f"/tmp/.X11-unix/X{number}").exists() and not Path(f"/tmp/.X{number}-lock").exists():
            break
    server = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 20
    while not Path(f"/tmp/.X11-unix/X{number}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    env = {k: v for k, v in os.environ.items() if k != "QT_QPA_PLATFORM"}
    env.update(DISPLAY=f":{number}", QT_QPA_PLATFORM="xcb")
    yield env
    server.terminate()
    server.wait(10)


def _session_events(data: Path) -> list[dict]:
    files = list(data.glob("*/events.jsonl"))
    if not files:
        return []
    return [json.loads(line) for line in files[0].read_text().splitlines() if line.strip()]


@pytest.mark.realtime
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_stop_signal_ends_the_demo_in_order(xvfb, tmp_path, sig):
    data = tmp_path / "data"
    proc = _kiosk("--demo", "--data-dir", data, env=xvfb)
    try:
        deadline = time.monotonic() + 120
        while not any(e.get("kind") == "state" for e in _session_events(data)):  # the session runs
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.2)
        time.sleep(1.0)
        t0 = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 130), err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "QBackingStore" not in err, err
    assert elapsed < 10.0, elapsed  # 2 s on a quiet machine; generous bound for a loaded one
    last = _session_events(data)[-1]
    assert last["kind"] == "state" and last["state"] == "end"  # the session's END is in its log


@pytest.mark.realtime
def test_a_stop_signal_ends_a_teaching_exam_in_order(xvfb, tmp_path):
    data = tmp_path / "data"
    proc = _kiosk("--mode", "teach", "--demo", "--trainee", "systematic", "--case", "appendicitis",
                  "--data-dir", data, env=xvfb)
    try:
        deadline = time.monotonic() + 120
        while not _session_events(data):  # the scripted trainee's exam has begun
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.2)
        time.sleep(1.0)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "QBackingStore" not in err, err
    assert elapsed < 10.0, elapsed  # well under 2 s on a quiet machine; generous bound for a loaded one
    last = _session_events(data)[-1]
    assert last["kind"] == "state" and last["state"] == "aborted"  # the exam's end is in its log
    exam = next(data.glob("*/events.jsonl")).parent
    assert (exam / "interrupted.json").is_file() and not (exam / "debrief.json").exists()  # kept, marked unfinished


@pytest.mark.realtime
@pytest.mark.parametrize("mode", ["study", "teach"])
def test_a_stop_signal_during_the_start_up_ends_it_at_once(xvfb, tmp_path, mode):
    data = tmp_path / "data"
    proc = _kiosk("--mode", mode, "--demo", "--data-dir", data, env=xvfb)
    try:
        time.sleep(2.0)  # importing Qt, torch and the first agent (the study's preload): seconds from a window
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "QBackingStore" not in err, err
    assert not list(data.glob("*/events.jsonl"))  # it stopped starting: no session or exam began
    # 0.04-0.06 s measured; waiting for the preload to finish took 2-3 s on a quiet machine, tens
    # of seconds on a loaded one
    assert elapsed < 5.0, elapsed


@pytest.mark.realtime
def test_a_second_kiosk_on_the_same_data_folder_is_refused(tmp_path):
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    data = tmp_path / "data"
    first = _kiosk("--source", "emulator", "--windowed", "--data-dir", data, env=env)
    try:
        deadline = time.monotonic() + 120
        lock = data / "kiosk.lock"
        while not (lock.exists() and lock.read_text().strip()):
            assert first.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        second = subprocess.run([sys.executable, "-m", "robopatient", "kiosk", "--source", "emulator", "--windowed",
                                 "--data-dir", str(data)], capture_output=True, text=True, timeout=120, env=env)
        assert second.returncode == 2, second.stderr
        line = second.stderr.strip().splitlines()[-1]
        assert line.startswith("robopatient kiosk: ") and "another kiosk is running" in line
        assert f"process {first.pid} " in line  # who holds it
        assert first.poll() is None  # the first one is untouched
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=60)
    assert first.returncode in (0, 130)
    third = _kiosk("--source", "emulator", "--windowed", "--data-dir", data, "--exit-after", "1", env=env)
    _, err = third.communicate(timeout=120)
    assert third.returncode == 0, err  # the lock went with its holder
