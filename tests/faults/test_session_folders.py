"""Corrupt and hostile session folders through `session resume` and `session export`: code in a
checkpoint never runs, damage falls back to what is intact, a busy folder is refused, and an
export is whole or absent."""

from __future__ import annotations

import csv
import io
import pickle
import signal
import subprocess
import sys
import zipfile

import pytest

from robopatient.session import logs

COMPARED = ("seq", "trial", "target_n", "track", "action", "amplitude", "pitch", "answer", "reward")


class Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))  # loading this creates the marker file


def _rows(folder):
    with open(folder / logs.TRIALS, newline="") as f:
        return [{c: r[c] for c in COMPARED} for r in csv.DictReader(f)]


def _last_checkpoint(folder):
    return folder / logs.read_trials(folder).rows[-1]["checkpoint"]


def _object_array_checkpoint(real: bytes, payload) -> bytes:
    """`real` (a checkpoint archive) with its structure member replaced by a pickled object array."""
    import numpy as np
    with zipfile.ZipFile(io.BytesIO(real)) as z:
        members = {n: z.read(n) for n in z.namelist()}
    buf = io.BytesIO()
    np.save(buf, np.array([payload], dtype=object), allow_pickle=True)
    members["structure.npy"] = buf.getvalue()
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return out.getvalue()


@pytest.mark.parametrize("plant, message", [
    ("pickle", "refused: a pickle stream"),
    ("object-array", "refused: it holds an array of Python objects"),
    ("torch-zip", "refused: not a checkpoint of this program (a zip archive holding"),
])
def test_planted_code_in_a_checkpoint_is_refused_and_never_runs(faults, session_copy, tmp_path, plant, message):
    marker = tmp_path / "payload-ran"
    path = _last_checkpoint(session_copy)
    if plant == "pickle":
        data = pickle.dumps({"agents": Payload(marker)})
    elif plant == "object-array":
        data = _object_array_checkpoint(path.read_bytes(), Payload(marker))
    else:
        import torch
        buf = io.BytesIO()
        torch.save({"agents": {"male": Payload(marker)}}, buf)  # torch's zip, a pickle inside
        data = buf.getvalue()
    path.write_bytes(data)
    before = faults.tree(session_copy)
    res = faults.robopatient("session", "resume", session_copy)
    assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert path.name in res.stderr
    assert not marker.exists()
    assert faults.tree(session_copy) == before


@pytest.mark.parametrize("damage", ["zero-filled checkpoint", "truncated checkpoint", "torn trials row"])
def test_damage_at_the_end_of_a_session_is_redone_from_what_is_intact(faults, session_copy, damage):
    original = _rows(session_copy)
    if damage == "torn trials row":
        data = (session_copy / logs.TRIALS).read_bytes()
        (session_copy / logs.TRIALS).write_bytes(data[:-40])
    else:
        path = _last_checkpoint(session_copy)
        data = path.read_bytes()
        path.write_bytes(bytes(len(data)) if damage.startswith("zero") else data[:100])
    res = faults.robopatient("session", "resume", session_copy, "--quiet")
    assert res.returncode == 0, res.stderr
    assert "END end completed=5/5" in res.stdout
    assert _rows(session_copy) == original  # the redone trial decided and was answered the same
    assert list((session_copy / "discarded").rglob("*"))  # what was damaged is kept aside


def test_corrupt_row_in_the_middle_stops_with_file_and_line_and_changes_nothing(faults, session_copy):
    lines = (session_copy / logs.TRIALS).read_bytes().splitlines(keepends=True)
    lines[2] = b"1,2,3\n"
    (session_copy / logs.TRIALS).write_bytes(b"".join(lines))
    before = faults.tree(session_copy)
    res = faults.robopatient("session", "resume", session_copy)
    assert res.returncode == 2 and "trials.csv: line 3" in res.stderr
    assert faults.tree(session_copy) == before


@pytest.mark.realtime
def test_a_running_session_cannot_be_resumed_by_a_second_process(faults, tmp_path):
    cmd = [sys.executable, "-m", "robopatient", "session", "run", "--autopilot", "parametric",
           "--participant", "P1", "--audio", "none", "--quiet", "--out", str(tmp_path)]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = first.stdout.readline()
        assert line.startswith("SESSION "), line
        folder = line.split(" ", 1)[1].strip()
        second = faults.robopatient("session", "resume", folder)
        assert second.returncode == 2
        assert f"in use by process {first.pid}" in second.stderr and "session run" in second.stderr
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(10)
    # The killed holder's lock went with it: a resume may take the folder now.
    third = subprocess.Popen([sys.executable, "-m", "robopatient", "session", "resume", folder, "--quiet"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert third.stdout.readline().startswith("SESSION ")
    finally:
        third.send_signal(signal.SIGKILL)
        third.wait(10)


@pytest.mark.slow
def test_export_into_a_used_folder_is_refused_and_force_replaces_it_whole(faults, finished, tmp_path):
    out = tmp_path / "export"
    assert faults.robopatient("session", "export", finished, "--out", out).returncode == 0
    before = faults.tree(out)
    res = faults.robopatient("session", "export", finished, "--out", out, "--subject", "2")
    assert res.returncode == 2 and "not empty" in res.stderr and "--force" in res.stderr
    assert faults.tree(out) == before
    res = faults.robopatient("session", "export", finished, "--out", out, "--subject", "2", "--force")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["S2"]  # whole: nothing of the first export left
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name or ".old-" in p.name]
