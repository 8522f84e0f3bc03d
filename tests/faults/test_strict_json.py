"""No NaN or Infinity in any JSON the program writes: every writer goes through one helper
(robopatient.files.to_json), where a non-finite measure is a documented null (or, for files
whose readers need every number, an error). Each writer is fed a non-finite value here and its
output read back with a parser that refuses NaN and Infinity."""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

from robopatient import cli, files
from robopatient.records.events import EVENTS, append_events
from robopatient.records.mapping import mapping_name, write_mapping
from robopatient.session import checkpoint, logs

HOST = Path(cli.__file__).resolve().parent
NON_FINITE = {"nan": float("nan"), "inf": float("inf"), "np_ninf": np.float64("-inf"), "array": np.array([1.0, np.nan])}
# json.dumps outside the helper: TOML strings (JSON's escapes are TOML's), a child process's own probe line
OUTSIDE = {"cli_config.py", "files.py", "selftest/checks.py"}


def strict(text: str):
    def refuse(constant):
        raise AssertionError(f"{constant} in {text[:200]!r}")
    return json.loads(text, parse_constant=refuse)


def test_every_json_writer_goes_through_the_one_helper():
    found = []
    for path in sorted(HOST.rglob("*.py")):
        rel = path.relative_to(HOST).as_posix()
        if rel in OUTSIDE:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in ("dumps", "dump") and \
                    isinstance(node.value, ast.Name) and node.value.id == "json":
                found.append(f"{rel}:{node.lineno}")
    assert not found, "write JSON with robopatient.files.to_json (strict, non-finite -> null): " + ", ".join(found)


def test_the_helper_writes_null_for_a_non_finite_measure_or_refuses_in_strict_mode():
    out = strict(files.to_json({**NON_FINITE, "ok": 1.5, "nested": [{"x": math.inf}]}))
    assert out == {"nan": None, "inf": None, "np_ninf": None, "array": [1.0, None], "ok": 1.5, "nested": [{"x": None}]}
    with pytest.raises(ValueError):
        files.to_json({"x": math.nan}, strict=True)


def test_session_json_events_checkpoint_and_mapping_hold_no_nan(tmp_path):
    log = logs.SessionLog.create(tmp_path, "P1", {"schema": logs.SCHEMA, "participant": "P1", "plan": [],
                                                  "config": {}, "measure": NON_FINITE}, {"agent": math.nan})
    try:
        folder = log.folder
        assert strict((folder / logs.META).read_text())["measure"] == {"nan": None, "inf": None, "np_ninf": None,
                                                                        "array": [1.0, None]}
        append_events(folder, [{"kind": "x", **NON_FINITE}])
        assert strict((folder / EVENTS).read_text().splitlines()[-1])["nan"] is None
        # a checkpoint's structure is strict JSON too, and gives the non-finite number back exactly
        data = checkpoint.dumps({"best": math.inf, "loss": math.nan})
        import io
        import zipfile
        structure = np.load(io.BytesIO(zipfile.ZipFile(io.BytesIO(data)).read(checkpoint.STRUCTURE + ".npy")))
        strict(structure.tobytes().decode())
        back = checkpoint.loads(data)
        assert back["best"] == math.inf and math.isnan(back["loss"])

        class Row:
            def to_dict(self):
                return {"force_n": 5.0, "amplitude": math.nan, "pitch": np.float64("inf")}
        write_mapping(folder, "male", [Row()])
        assert strict((folder / mapping_name("male")).read_text())["rows"] == [
            {"force_n": 5.0, "amplitude": None, "pitch": None}]
    finally:
        logs.FOLDER_LOCK.release(log.folder)


def _exam(data: Path, debrief: str) -> None:
    folder = data / "e1"
    folder.mkdir(parents=True)
    (folder / "exam.json").write_text(json.dumps({"schema": "robopatient.exam/1", "trainee": "alice",
                                                  "mode": "practice", "created": "2026-03-01T10:00:00",
                                                  "case": {"name": "normal"}}))
    (folder / "debrief.json").write_text(debrief)


def test_teach_history_json_holds_no_nan(tmp_path, capsys):
    _exam(tmp_path, '{"score": NaN, "verdict": "pass", "duration_s": Infinity, "checklist": []}')
    assert cli.main(["teach", "history", "--data-dir", str(tmp_path), "--json"]) == 0
    exam = strict(capsys.readouterr().out)["trainees"][0]["exams"][0]
    assert exam["score"] is None and exam["duration_s"] is None


def test_monitor_json_holds_no_nan(monkeypatch, capsys):
    from robopatient.sources import cli_monitor
    monkeypatch.setattr(cli_monitor.RunningStats, "mean", lambda self: math.nan)
    monkeypatch.setattr(cli_monitor.RunningStats, "rate_hz", lambda self: math.inf)
    assert cli.main(["monitor", "--source", "emulator", "--duration", "0.3", "--json"]) == 0
    summary = strict(capsys.readouterr().out)
    assert summary["mean_total_n"] is None and summary["rate_hz"] is None


def test_a_bench_json_holds_no_nan(monkeypatch, capsys):
    from robopatient.teaching import cli_bench
    monkeypatch.setattr(cli_bench, "measure_latency", lambda presses: {t.key: math.nan for t in cli_bench.JUDGED})
    monkeypatch.setattr(cli_bench, "measure_throughput", lambda block, repeats: {"frames_per_s": math.inf})
    assert cli.main(["bench", "teach", "--json"]) == 0
    result = strict(capsys.readouterr().out)
    assert result["frames_per_s"] is None and all(v["verdict"] == "SKIP" for v in result["verdicts"])
