"""xAPI statements from exam folders of both debrief formats, the password's sources, the outbox's bookkeeping."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from robopatient.config import ConfigError, XapiConfig
from robopatient.records import outbox as ob
from robopatient.records import xapi


def _folder(tmp_path: Path, name: str, trainee: str, debrief: dict | None, interrupted: bool = False) -> Path:
    folder = tmp_path / name
    folder.mkdir()
    (folder / "exam.json").write_text(json.dumps({
        "schema": "robopatient.exam/1", "trainee": trainee, "mode": "assessment", "created": "2026-03-01T10:00:00",
        "case": {"name": "appendicitis", "title": "Acute appendicitis"}, "host": {"node": "kiosk-3"}}))
    if debrief is not None:
        (folder / "debrief.json").write_text(json.dumps(debrief))
    if interrupted:
        (folder / "interrupted.json").write_text("{}")
    return folder


CFG = XapiConfig(endpoint="http://127.0.0.1:9/xAPI/", activity_base="https://school.example/xapi")
NEW = {"score": 62.5, "verdict": "fail", "duration_s": 41.234, "finished": "2026-03-01T10:01:00",
       "answer": {"named": "rif", "correct": True},
       "checklist": [{"id": "force_safe", "passed": False, "critical": True, "detail": "Too hard", "tip": "t"}]}


def test_a_finished_exam_of_the_current_format(tmp_path):
    attempted, completed = xapi.exam_statements(_folder(tmp_path, "e1", "alice", NEW), CFG)
    assert attempted["verb"]["id"] == xapi.VERBS["attempted"] and "result" not in attempted
    r = completed["result"]
    assert r["score"] == {"scaled": 0.625, "raw": 62.5, "min": 0, "max": 100}
    assert r["success"] is False and r["completion"] is True and r["duration"] == "PT41.23S"
    assert r["extensions"]["https://school.example/xapi/extension/checklist"] == [
        {"id": "force_safe", "passed": False, "critical": True, "detail": "Too hard"}]
    assert completed["object"]["id"] == "https://school.example/xapi/case/appendicitis"
    assert completed["actor"]["account"] == {"homePage": CFG.account_home_page, "name": "alice"}
    assert completed["context"]["registration"] == attempted["context"]["registration"]
    assert completed["timestamp"].startswith("2026-03-01T10:01:00.000") and completed["timestamp"][23] in "+-Z"
    # Stable ids: the same folder gives the same statements; another folder, other ids.
    assert xapi.exam_statements(tmp_path / "e1", CFG) == [attempted, completed]
    other = xapi.exam_statements(_folder(tmp_path, "e2", "alice", NEW), CFG)
    assert {s["id"] for s in other}.isdisjoint({attempted["id"], completed["id"]})


def test_older_interrupted_and_anonymous_exams(tmp_path):
    old = {"score": 70, "duration_s": 60.0, "checklist": [{"item": "Tender region named", "passed": False}]}
    _, completed = xapi.exam_statements(_folder(tmp_path, "old", "bob", old), CFG)
    assert "success" not in completed["result"]  # no verdict: success unknown
    assert completed["result"]["extensions"]["https://school.example/xapi/extension/checklist"][0]["id"] == \
        "Tender region named"
    (only,) = xapi.exam_statements(_folder(tmp_path, "cut", "bob", None, interrupted=True), CFG)
    assert only["verb"]["id"] == xapi.VERBS["attempted"]
    assert xapi.exam_statements(_folder(tmp_path, "running", "bob", None), CFG) == []
    assert xapi.exam_statements(_folder(tmp_path, "anon", "", NEW), CFG) == []
    with pytest.raises(ValueError):
        (tmp_path / "torn").mkdir()
        (tmp_path / "torn" / "exam.json").write_text("{")
        xapi.exam_statements(tmp_path / "torn", CFG)


def test_the_password_comes_from_a_file_or_the_environment(tmp_path, monkeypatch):
    monkeypatch.delenv(xapi.PASSWORD_ENV, raising=False)
    with pytest.raises(ConfigError, match=xapi.PASSWORD_ENV):
        xapi.LrsClient.from_config(CFG)
    monkeypatch.setenv(xapi.PASSWORD_ENV, "from-env")
    assert xapi.LrsClient.from_config(CFG).secret == "from-env"
    (tmp_path / "pw").write_text("from-file\nignored\n")
    assert xapi.password(XapiConfig(password_file=str(tmp_path / "pw"))) == "from-file"
    with pytest.raises(ConfigError) as missing:
        xapi.password(XapiConfig(password_file=str(tmp_path / "nope")))
    assert "from-env" not in str(missing.value)
    with pytest.raises(ConfigError, match="not an http"):
        xapi.LrsClient.from_config(XapiConfig(endpoint="ftp://x/"))


def test_an_unreachable_lrs_keeps_everything_waiting(tmp_path):
    _folder(tmp_path, "e1", "alice", NEW)
    _folder(tmp_path, "e2", "bob", None)  # running: not yet
    box = ob.Outbox(tmp_path)
    assert box.collect(CFG) == 2 and box.collect(CFG) == 0  # each ended exam once
    client = xapi.LrsClient("http://127.0.0.1:9/xAPI/", "u", "secret-pw", timeout_s=2.0)  # port 9: nothing there
    result = box.send(client)
    assert (result.sent, result.waiting, result.rejected) == (0, 2, 0) and result.error
    assert "secret-pw" not in result.error
    (tmp_path / "e2" / "debrief.json").write_text(json.dumps(NEW))
    assert box.collect(CFG) == 2
    assert len(box.waiting()) == 4


def test_two_senders_on_one_outbox_do_not_trip_over_each_other(tmp_path):
    _folder(tmp_path, "e1", "alice", NEW)
    box, other = ob.Outbox(tmp_path), ob.Outbox(tmp_path)
    box.collect(CFG)

    class TakesOneAway:  # the other sender (records sync beside the kiosk) moves a statement first
        def post(self, statements):
            first = box.waiting()[0]
            os.replace(first, other.sent / first.name)
    result = box.send(TakesOneAway())
    assert (result.sent, result.waiting, result.rejected) == (2, 0, 0)
    assert len(list(box.sent.iterdir())) == 2 and not list(box.rejected.iterdir())
