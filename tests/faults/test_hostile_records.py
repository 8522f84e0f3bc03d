"""The records' readers and writers through the input gate: a data folder from anyone (planted
links, FIFOs, deep nesting, huge files) is reported or set aside, never followed, never a
traceback; the outside files stay byte-identical."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import pytest

from robopatient import files
from robopatient.config import ConfigError, XapiConfig
from robopatient.errors import RobopatientError
from robopatient.records import outbox as ob
from robopatient.records import trainee_index as ti
from robopatient.records import xapi
from robopatient.records.instance import InstanceLock

CFG = XapiConfig(endpoint="http://127.0.0.1:9/xAPI/", activity_base="https://school.example/xapi")
DEBRIEF = {"score": 80.0, "verdict": "pass", "duration_s": 30.0, "finished": "2026-03-01T10:01:00", "checklist": []}
DEEP = "[" * 50_000 + "]" * 50_000


def _exam(data: Path, name: str, debrief: str | None = None) -> Path:
    folder = data / name
    folder.mkdir(parents=True)
    (folder / "exam.json").write_text(json.dumps({
        "schema": "robopatient.exam/1", "trainee": "alice", "mode": "practice", "created": "2026-03-01T10:00:00",
        "case": {"name": "normal", "title": "Normal"}, "host": {"node": "kiosk-1"}}))
    (folder / "debrief.json").write_text(json.dumps(DEBRIEF) if debrief is None else debrief)
    return folder


def _hostile(kind: str, path: Path, outside: Path) -> None:
    if kind == "deep":
        path.write_text(DEEP)
    elif kind == "link":
        path.unlink(missing_ok=True)
        path.symlink_to(outside)
    elif kind == "fifo":
        path.unlink(missing_ok=True)
        os.mkfifo(path)
    else:  # huge: sparse, no disk space
        with open(path, "wb") as f:
            f.truncate(files.LIMITS["debrief"] + 1)


def _in_time(fn, seconds: float = 30.0):
    """fn() in a thread (a FIFO opened for reading would block for ever): its result, or its error raised."""
    out: list = []

    def call():
        try:
            out.append((True, fn()))
        except BaseException as exc:  # re-raised below, in the test's thread
            out.append((False, exc))
    worker = threading.Thread(target=call, daemon=True)
    worker.start()
    worker.join(seconds)
    assert out, "blocked (a FIFO was opened for reading)"
    ok, value = out[0]
    if not ok:
        raise value
    return value


@pytest.mark.parametrize("kind", ["deep", "link", "fifo", "huge"])
def test_the_trainee_index_reports_a_hostile_debrief_as_unreadable(kind, tmp_path):
    outside = tmp_path / "outside.json"
    outside.write_text(json.dumps({**DEBRIEF, "score": 5.0}))
    _exam(tmp_path / "data", "good")
    _hostile(kind, _exam(tmp_path / "data", "bad") / "debrief.json", outside)
    rec = _in_time(lambda: ti.read_exam(tmp_path / "data" / "bad"))
    assert rec.status == "unreadable" and rec.error.startswith("debrief.json: ") and rec.score is None, rec
    with ti.TraineeIndex(tmp_path / "data") as index:
        index.update()
        assert {e.folder: e.status for e in index.exams()} == {"good": "finished", "bad": "unreadable"}


@pytest.mark.parametrize("kind", ["deep", "link", "fifo", "huge"])
def test_xapi_statements_refuse_a_hostile_exam_file_and_the_outbox_skips_it(kind, tmp_path):
    outside = tmp_path / "outside.json"
    outside.write_text(json.dumps({**DEBRIEF, "score": 5.0}))
    before = outside.read_bytes()
    bad = _exam(tmp_path / "data", "bad")
    _hostile(kind, bad / "debrief.json", outside)
    with pytest.raises(RobopatientError, match="debrief.json"):
        _in_time(lambda: xapi.exam_statements(bad, CFG))
    _exam(tmp_path / "data", "good")
    box = ob.Outbox(tmp_path / "data")
    assert _in_time(lambda: box.collect(CFG)) == 2  # the good exam's two statements; the bad one skipped
    assert outside.read_bytes() == before


class _Lrs:
    """The learning record store's client at its API boundary: what was posted."""

    def __init__(self):
        self.posted: list = []

    def post(self, statements):
        self.posted += statements


def test_a_link_planted_in_the_outbox_is_set_aside_never_sent(tmp_path):
    secret = tmp_path / "outside.json"
    secret.write_text(json.dumps({"id": "x", "verb": {"id": "stolen"}}))
    before = secret.read_bytes()
    box = ob.Outbox(tmp_path / "data")
    box.add(_exam(tmp_path / "data", "e1"), CFG)
    (box.pending / "planted.json").symlink_to(secret)
    lrs = _Lrs()
    result = box.send(lrs)
    assert result.sent == 2 and result.rejected == 1 and result.waiting == 0
    assert all(s["verb"]["id"] != "stolen" for s in lrs.posted)
    assert (box.rejected / "planted.reason.txt").read_text().startswith("unreadable outbox file")
    assert secret.read_bytes() == before


def test_statements_never_carry_nan_or_infinity(tmp_path):
    bad = _exam(tmp_path / "data", "e1", '{"score": NaN, "verdict": "pass", "duration_s": Infinity}')
    _, completed = xapi.exam_statements(bad, CFG)
    assert "score" not in completed["result"] and "duration" not in completed["result"]
    box = ob.Outbox(tmp_path / "data")
    box.add(bad, CFG)
    for p in box.waiting():
        json.loads(p.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in {p}"))


def test_a_planted_kiosk_lock_link_leaves_the_outside_file_byte_identical(tmp_path):
    outside = tmp_path / "precious.txt"
    outside.write_bytes(b"a file elsewhere\n")
    data = tmp_path / "data"
    data.mkdir()
    (data / "kiosk.lock").symlink_to(outside)
    with pytest.raises(RobopatientError, match="kiosk.lock.*symbolic link"):
        InstanceLock(data).acquire()
    assert outside.read_bytes() == b"a file elsewhere\n"


def test_a_fifo_as_the_lrs_password_file_is_refused_not_waited_for(tmp_path):
    os.mkfifo(tmp_path / "pw")
    with pytest.raises(ConfigError, match="not a regular file"):
        _in_time(lambda: xapi.password(XapiConfig(password_file=str(tmp_path / "pw"))))
