"""Exam records to a real learning record store (ralph, file-system backend, basic auth, 127.0.0.1):
statements as the LRS returns them, an LRS that goes away mid-way, and every statement stored once."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robopatient.config import config_from_dict
from robopatient.records import outbox as ob
from robopatient.records.xapi import VERBS, LrsClient, XapiError

from . import lrs as lrs_mod

pytestmark = pytest.mark.skipif(not lrs_mod.available(),
                                reason="missing tool: ralph LRS (scripts/setup installs it in .venv-lrs)")

# Every exam runs in a subprocess with the password in a file: it must never show anywhere.
RUNS = [("alice", "systematic", "appendicitis"), ("bob", "careless", "appendicitis"),
        ("alice", "careless", "normal"), ("carol", "systematic", "cholecystitis")]


def _robopatient(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", *args], capture_output=True, text=True, timeout=300,
                          env={**os.environ, **(env or {})})


def _config(tmp_path: Path, endpoint: str) -> Path:
    secret = tmp_path / "lrs-password"
    secret.write_text(lrs_mod.PASSWORD + "\n")
    cfg = tmp_path / "records.toml"
    cfg.write_text(f'[records.xapi]\nendpoint = "{endpoint}"\nusername = "{lrs_mod.USER}"\n'
                   f'password_file = "{secret}"\naccount_home_page = "{lrs_mod.HOME_PAGE}"\n'
                   'activity_base = "https://school.example/xapi/"\ntimeout_s = 3.0\n')
    return cfg


def _exam(cfg: Path, data: Path, trainee: str, who: str, case: str) -> tuple[Path, dict, str]:
    proc = _robopatient("teach", "run", "--case", case, "--trainee", who, "--fast", "--out", str(data),
                        "--trainee-id", trainee, "--config", str(cfg), "--json")
    assert proc.returncode == 0, proc.stderr
    first = next(line for line in proc.stderr.splitlines() if line.startswith("EXAM "))  # stdout: the JSON only
    return Path(first.split(" ", 1)[1]), json.loads(proc.stdout), proc.stdout + proc.stderr


def _all_statements(client: LrsClient) -> list[dict]:
    out, page = [], client.get("limit=100")
    out += page["statements"]
    while page.get("more"):
        page = client.get(page["more"].split("?", 1)[1])
        out += page["statements"]
    return out


def test_every_statement_arrives_exactly_once(tmp_path):
    server = lrs_mod.Lrs(tmp_path / "lrs")
    server.start()
    try:
        cfg = _config(tmp_path, server.endpoint)
        data = tmp_path / "data"
        client = LrsClient(server.endpoint, lrs_mod.USER, lrs_mod.PASSWORD)
        outputs = []

        # Online: each exam's statements reach the LRS when it ends.
        exams = []
        for trainee, who, case in RUNS[:2]:
            folder, debrief, out = _exam(cfg, data, trainee, who, case)
            exams.append((folder, debrief))
            outputs.append(out)
            assert "records: sent 2 statements to the LRS, 0 waiting" in out
        got = {s["id"]: s for s in _all_statements(client)}
        assert len(got) == 4
        for folder, debrief in exams:
            completed = [s for s in got.values() if s["verb"]["id"] == VERBS["completed"]
                         and s["context"]["extensions"]["https://school.example/xapi/extension/kiosk"]
                         and s["timestamp"] and s["result"]["duration"] == f"PT{debrief['duration_s']:.2f}S"
                         and s["actor"]["account"]["name"] == debrief["trainee"]]
            assert len(completed) == 1, got
            st = completed[0]
            assert st["actor"]["account"]["homePage"] == lrs_mod.HOME_PAGE
            assert st["object"]["id"] == "https://school.example/xapi/case/" + debrief["case"]
            assert st["result"]["score"]["scaled"] == pytest.approx(debrief["score"] / 100, abs=1e-4)
            if "verdict" in debrief:
                assert st["result"]["success"] is (debrief["verdict"] == "pass")
            else:  # a debrief without a verdict: success unknown, so left out
                assert "success" not in st["result"]
            checklist = st["result"]["extensions"]["https://school.example/xapi/extension/checklist"]
            assert [c["passed"] for c in checklist] == [c["passed"] for c in debrief["checklist"]]
            attempted = [s for s in got.values() if s["verb"]["id"] == VERBS["attempted"]
                         and s["context"]["registration"] == st["context"]["registration"]]
            assert len(attempted) == 1

        # The LRS goes away: exams still end, their statements wait in the outbox.
        server.stop()
        for trainee, who, case in RUNS[2:]:
            folder, _, out = _exam(cfg, data, trainee, who, case)
            outputs.append(out)
            assert "records: sent 0 statements to the LRS" in out and "waiting" in out
        assert len(ob.Outbox(data).waiting()) == 4
        down = _robopatient("records", "sync", "--data-dir", str(data), "--config", str(cfg), "--json")
        outputs.append(down.stdout + down.stderr)
        assert down.returncode == 1 and json.loads(down.stdout)["waiting"] == 4
        assert json.loads(down.stdout)["error"]

        # Back: the background sender, still backing off from the failures, delivers the backlog.
        xapi = config_from_dict({"records": {"xapi": {
            "endpoint": server.endpoint, "username": lrs_mod.USER, "password_file": str(tmp_path / "lrs-password"),
            "account_home_page": lrs_mod.HOME_PAGE, "activity_base": "https://school.example/xapi/",
            "retry_min_s": 0.2, "retry_max_s": 2.0, "timeout_s": 3.0}}}).records.xapi
        sender = ob.BackgroundSender(data, xapi).start()
        try:
            time.sleep(1.0)
            assert sender.last is not None and sender.last.error and sender.last.waiting == 4
            server.start()
            deadline = time.monotonic() + 60
            while ob.Outbox(data).waiting() and time.monotonic() < deadline:
                time.sleep(0.1)
            assert not ob.Outbox(data).waiting()
        finally:
            sender.stop()

        # Everything again (as if every answer had been lost): stored once all the same.
        for p in (data / ob.OUTBOX / "sent").iterdir():
            os.replace(p, data / ob.OUTBOX / "pending" / p.name)
        again = _robopatient("records", "sync", "--data-dir", str(data), "--config", str(cfg), "--json")
        outputs.append(again.stdout + again.stderr)
        resent = json.loads(again.stdout)
        assert again.returncode == 0 and (resent["sent"], resent["waiting"]) == (8, 0)

        statements = _all_statements(client)
        ids = [s["id"] for s in statements]
        lines = server.stored_lines()
        print(f"LRS exactly-once: {len(RUNS)} exams -> {len(set(ids))} distinct statements, {len(ids)} returned, "
              f"{len(lines)} stored; 8 resent")
        assert len(ids) == len(set(ids)) == 2 * len(RUNS) == len(lines)
        assert len({s["context"]["registration"] for s in statements}) == len(RUNS)
        for text in [*outputs, (server.root / "lrs.log").read_text(), *(
                p.read_text() for p in (data / ob.OUTBOX).rglob("*") if p.is_file())]:
            assert lrs_mod.PASSWORD not in text
    finally:
        server.stop()


def test_a_statement_the_lrs_refuses_is_set_aside(tmp_path):
    server = lrs_mod.Lrs(tmp_path / "lrs")
    server.start()
    try:
        cfg = _config(tmp_path, server.endpoint)
        data = tmp_path / "data"
        _exam(cfg, data, "alice", "systematic", "normal")
        box = ob.Outbox(data)
        bad = {"id": "0b7a3c57-51b8-4b55-a9b1-3c5a8f8d0f10", "actor": {"name": "no identifier"},
               "verb": {"id": "not an IRI"}, "object": {"id": "x"}}
        (box.pending / f"{bad['id']}.json").write_text(json.dumps(bad))
        (box.pending / "torn.json").write_text("{")
        shutil.copy(next((box.root / "sent").iterdir()), box.pending / "resend.json")
        client = LrsClient(server.endpoint, lrs_mod.USER, lrs_mod.PASSWORD)
        result = box.send(client, batch=10)
        assert (result.sent, result.waiting, result.rejected) == (1, 0, 2)
        assert (box.rejected / f"{bad['id']}.json").exists() and "HTTP 4" in (
            box.rejected / f"{bad['id']}.reason.txt").read_text()
        assert (box.rejected / "torn.json").exists()
        with pytest.raises(XapiError) as wrong:
            LrsClient(server.endpoint, lrs_mod.USER, "not-the-password").post([])
        assert wrong.value.status == 401 and wrong.value.retry and "not-the-password" not in str(wrong.value)
    finally:
        server.stop()
