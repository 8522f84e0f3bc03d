"""One writer per session folder: a second resume (or a resume while a session runs) is refused,
naming who holds it; a killed holder leaves no stale lock."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from robopatient.session import lock
from robopatient.session.logs import recover


def test_a_running_session_cannot_be_resumed_by_a_second_process(tmp_path):
    cmd = [sys.executable, "-m", "robopatient", "session", "run", "--autopilot", "parametric",
           "--participant", "P1", "--audio", "none", "--quiet", "--out", str(tmp_path)]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = first.stdout.readline()
        assert line.startswith("SESSION "), (line, first.stderr.read() if first.poll() is not None else "")
        folder = line.split(" ", 1)[1].strip()
        second = subprocess.run([sys.executable, "-m", "robopatient", "session", "resume", folder],
                                capture_output=True, text=True, timeout=60)
        assert second.returncode == 2
        assert f"in use by process {first.pid}" in second.stderr and "session run" in second.stderr
        assert not (tmp_path / os.path.basename(folder) / "discarded").exists()  # nothing was touched
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(10)
    # The killed holder's lock went with it: the folder can be resumed now.
    point = recover(folder)
    assert point.next_position is not None
    lock.release(folder)


def test_an_open_engine_holds_its_folder_until_closed(tmp_path, helpers):
    engine, source, _ = helpers.virtual_session(helpers.short_config(), tmp_path, participants=())
    try:
        with pytest.raises(lock.SessionInUse, match=rf"in use by process {os.getpid()}"):
            recover(engine.folder)
    finally:
        engine.close()
        source.close()
    recover(engine.folder)  # closed: free again
    with pytest.raises(lock.SessionInUse):
        recover(engine.folder)  # ... and the resume above now holds it
    lock.release(engine.folder)
