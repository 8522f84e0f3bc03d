"""Disk full while a session runs and while exporting: the command says so, what was committed
stays intact, and after space is freed the session resumes to its end.

On a real small filesystem (an ext4 image on a loop device; needs root, as on CI) and, where
loop mounts fail, with OSError(ENOSPC) injected at the log's write boundary (in process)."""

from __future__ import annotations

import contextlib
import errno
import io
import os
import shutil
from pathlib import Path

from robopatient import cli
from robopatient.session import logs


def _fill(mount: Path, leave: int) -> Path:
    """A filler file (written, not sparse) that leaves about `leave` bytes free."""
    filler = mount / "filler"
    left = shutil.disk_usage(mount).free - leave
    with open(filler, "wb") as f:
        while left > 0:
            left -= f.write(b"\1" * min(1 << 20, left))
        f.flush()
        os.fsync(f.fileno())
    return filler


def test_disk_full_mid_session_keeps_committed_trials_and_resume_finishes(faults, small_fs, short_config):
    filler = _fill(small_fs, 170_000)  # a 5-trial session needs ~330 kB
    res, folder = faults.run_fast(short_config, small_fs / "data")
    assert res.returncode == 1, (res.stdout, res.stderr)
    assert "No space left on device" in res.stdout + res.stderr
    assert folder is not None
    rows = logs.read_trials(folder).rows
    assert 0 < len(rows) < 5
    assert logs.check_rows(folder, rows, logs.read_meta(folder)["plan"]) == (len(rows), 1)  # intact
    filler.unlink()
    res = faults.robopatient("session", "resume", folder, "--quiet")
    assert res.returncode == 0, res.stderr
    assert "END end completed=5/5" in res.stdout
    assert [r["seq"] for r in logs.read_trials(folder).rows] == ["1", "2", "3", "4", "5"]


def test_disk_full_during_export_leaves_no_partial_export(faults, finished, small_fs):
    _fill(small_fs, 40_000)
    res = faults.robopatient("session", "export", finished, "--out", small_fs / "export")
    assert res.returncode == 2 and "No space left on device" in res.stderr
    assert sorted(p.name for p in small_fs.iterdir()) == ["filler", "lost+found"]


def test_injected_enospc_at_the_write_boundary_ends_the_session_and_resume_finishes(
        short_config, tmp_path, monkeypatch):
    real, calls = logs.append_durable, []

    def full_on_third_row(path, data, fsync=True):
        if Path(path).name == logs.TRIALS:
            calls.append(path)
            if len(calls) == 3:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, data, fsync)

    monkeypatch.setattr(logs, "append_durable", full_on_third_row)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(["session", "run", "--config", str(short_config), "--autopilot", "parametric",
                         "--participant", "P1", "--fast", "--quiet", "--out", str(tmp_path / "d")])
    assert code == 1 and "No space left on device" in out.getvalue()
    folder = Path(out.getvalue().splitlines()[0].split(" ", 1)[1])
    assert len(logs.read_trials(folder).rows) == 2
    monkeypatch.setattr(logs, "append_durable", real)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(["session", "resume", str(folder), "--quiet"]) == 0
    assert "END end completed=5/5" in out.getvalue()
