"""Files from anyone through the one input gate (robopatient.files), as a user hands them over:
devices, FIFOs, deep nesting, huge files, bytes that are not UTF-8. Each is one line naming the
file and exit 2, never a hang, a traceback or memory without bound; an internal error is exit 1
with "internal error" and the file the traceback was written to."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from robopatient import cli


def _fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)
    return path


def _deep(tmp_path: Path) -> Path:
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n")
    return path


def _huge(tmp_path: Path) -> Path:
    path = tmp_path / "huge.toml"
    with open(path, "wb") as f:
        f.truncate(2 << 30)  # sparse: 2 GiB of zeros on no disk space
    return path


def _latin1(tmp_path: Path) -> Path:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    return path


GIVEN = {"/dev/zero": lambda tmp: Path("/dev/zero"), "fifo": _fifo, "deep": _deep, "huge": _huge,
         "not-utf8": _latin1}
WORDS = {"/dev/zero": "not a regular file", "fifo": "not a regular file", "deep": "nested",
         "huge": "more than", "not-utf8": "not UTF-8"}
COMMANDS = {
    "case": lambda p, out: ["teach", "run", "--case", str(p), "--fast", "--out", str(out)],
    "trainee": lambda p, out: ["teach", "run", "--case", "normal", "--trainee", str(p), "--fast", "--out", str(out)],
    "config": lambda p, out: ["session", "run", "--config", str(p), "--autopilot", "parametric", "--participant",
                              "P1", "--fast", "--out", str(out)],
}


def _main_in_time(argv: list[str], seconds: float = 60.0) -> int:
    result: list[int] = []
    worker = threading.Thread(target=lambda: result.append(cli.main(argv)), daemon=True)
    worker.start()
    worker.join(seconds)
    return result[0] if result else -1


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX only: FIFOs and /dev/zero")
@pytest.mark.parametrize("kind", sorted(GIVEN))
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_devices_fifos_deep_huge_and_non_utf8_files_are_one_line_errors(tmp_path, capsys, command, kind):
    import tracemalloc
    path = GIVEN[kind](tmp_path)
    out = tmp_path / "out"
    tracemalloc.start()
    try:
        rc = _main_in_time(COMMANDS[command](path, out))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        if kind == "fifo" and rc == -1:  # unblock the reader before failing
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
    err = capsys.readouterr().err
    assert rc == 2, (rc, err)
    assert err.count("\n") == 1 and str(path) in err and WORDS[kind] in err and "Traceback" not in err, err
    assert peak < 256 << 20  # never read whole: /dev/zero took 22.5 GB before the OOM killer
    assert not out.exists()


def test_an_internal_error_is_exit_1_with_where_the_traceback_was_written(tmp_path, capsys, monkeypatch):
    from robopatient.teaching import cli_cases
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))

    def broken(args):
        raise KeyError("a bug")
    monkeypatch.setattr(cli_cases, "run", broken)
    assert cli.main(["teach", "cases"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("robopatient teach cases: internal error (KeyError") and err.count("\n") == 1, err
    written = Path(err.rstrip().rsplit(" ", 1)[1])
    assert written.parent == tmp_path / "state" / "robopatient" / "internal-errors"
    assert "KeyError: 'a bug'" in written.read_text() and "Traceback" in written.read_text()


def test_emulator_commands_with_bad_numbers_are_refused_with_the_reason(tmp_path):
    """`robopatient emulate` control lines on stdin: `press nan nan` used to kill the emulator."""
    import subprocess
    import sys
    lines = ["press nan nan", "force inf", "drop -1", "dead 9", "stall 1e999", "press 10", "press 10 20", "quit"]
    proc = subprocess.run([sys.executable, "-m", "robopatient", "emulate", "--profile", "live", "--duration", "30"],
                          input="".join(f"{line}\n" for line in lines), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    replies = [r for r in proc.stdout.splitlines() if not r.startswith("PTY ")]
    assert replies[:6] == [
        "ERR bad arguments for 'press': nan is outside -1000..1000",
        "ERR bad arguments for 'force': inf is outside -50..500",
        "ERR bad arguments for 'drop': -1 is outside 0..1e+06",
        "ERR bad arguments for 'dead': 9 is outside 1..4",
        "ERR bad arguments for 'stall': 1e999 is outside 0..3600",
        "ERR bad arguments for 'press': argument 2 is missing"], replies
    assert replies[6:] == ["OK press 10 20", "BYE"]  # still alive and obeying


@pytest.mark.parametrize("value", ["nan", "inf", "-1"])
def test_kiosk_exit_after_must_be_a_finite_number_of_seconds(capsys, value):
    assert cli.main(["kiosk", "--demo", "--exit-after", value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("robopatient kiosk: --exit-after must be") and err.count("\n") == 1, err


def test_a_case_name_with_a_trailing_newline_is_refused(tmp_path, capsys):
    case = tmp_path / "c.toml"
    case.write_text('name = "t\\n"\ntitle = "T"\nsummary = "s"\n[[site]]\nname = "a"\nregion = "right_iliac"\n'
                    'spread_mm = [20.0, 20.0]\nonset_n = 3.0\ngain = 2.0\n')
    assert cli.main(["teach", "run", "--case", str(case), "--fast", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert str(case) in err and "name" in err and not (tmp_path / "x").exists(), err


def test_a_voice_profile_track_out_of_range_is_refused_before_the_exam_folder(tmp_path, capsys):
    import json
    profile = tmp_path / "female.json"
    profile.write_text(json.dumps({"schema": "robopatient.voice_profile/1", "voice": "female",
                                   "points": [{"pain": 20, "amplitude": 0.5, "pitch": 1.0}], "tracks": {"mild": 99}}))
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[teaching]\nvoice = "female"\nprofiles = {{female = "{profile}"}}\n')
    out = tmp_path / "x"
    assert cli.main(["teach", "run", "--case", "normal", "--config", str(cfg), "--fast", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(profile) in err and "tracks.mild" in err and err.count("\n") == 1, err
    assert not out.exists()  # no exam folder left behind


def test_the_json_the_program_writes_is_strict_a_non_finite_measure_is_null(tmp_path):
    import json

    import numpy as np

    from robopatient.teaching.exam_log import DEBRIEF, ExamLog

    def strict(text: str):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the JSON written"))
    ExamLog(tmp_path).write_debrief({"score": float("nan"), "peak": np.float32("inf"), "ok": 1.5,
                                     "forces": np.array([1.0, np.nan]), "nested": [{"x": -float("inf")}]})
    assert strict((tmp_path / DEBRIEF).read_text()) == {"score": None, "peak": None, "ok": 1.5,
                                                        "forces": [1.0, None], "nested": [{"x": None}]}


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX only: FIFOs and /dev/zero")
@pytest.mark.parametrize("kind", ["junk", "/dev/zero", "fifo"])
def test_a_junk_replay_trace_is_refused_before_the_exam_folder(tmp_path, capsys, kind):
    path = {"/dev/zero": lambda: Path("/dev/zero"), "fifo": lambda: _fifo(tmp_path)}.get(kind, lambda: None)()
    if path is None:
        path = tmp_path / "junk.txt"
        path.write_bytes(bytes(range(256)) * 12)
    out = tmp_path / "x"
    rc = _main_in_time(["teach", "run", "--case", "normal", "--source", "replay", "--path", str(path), "--fast",
                        "--out", str(out)])
    if kind == "fifo" and rc == -1:
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
    err = capsys.readouterr().err
    assert rc == 2 and str(path) in err and err.count("\n") == 1, (rc, err)
    assert not out.exists()  # it used to leave an aborted exam folder (exit 1)


def _exam_seconds(presses: int, tmp_path: Path) -> float:
    """Wall time of one virtual exam whose scripted trainee has `presses` short presses; the exam
    stops at teaching.max_duration_s (60 s here) whatever the script holds, as a kiosk's would."""
    import dataclasses
    import time

    from robopatient.clock import VirtualClock
    from robopatient.config import Config
    from robopatient.sources import open_source
    from robopatient.teaching.abdomen import REGIONS, AbdomenMap
    from robopatient.teaching.cases import shipped_cases
    from robopatient.teaching.conclusion import Conclusion
    from robopatient.teaching.create import new_exam
    from robopatient.teaching.scripted_trainee import ScriptedTrainee, ScriptPress

    config = Config()
    config = dataclasses.replace(config, teaching=dataclasses.replace(config.teaching, max_duration_s=60.0))
    amap = AbdomenMap.from_config(config.teaching.abdomen)
    script, t = [], 0.5
    for i in range(presses):
        script.append(ScriptPress(t, *amap.region_centre_mm(REGIONS[i % len(REGIONS)]), 8.0, 0.1, 0.05, 0.1))
        t = script[-1].end_s + 0.1
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    engine = new_exam(config, source, shipped_cases()["normal"], clock=clock, data_dir=tmp_path / str(presses),
                      trainee_id="scale")
    t0 = time.perf_counter()
    try:
        engine.run_virtual(ScriptedTrainee("many", script, Conclusion.parse("none")))
    finally:
        engine.close()
        source.close()
    return time.perf_counter() - t0


@pytest.mark.slow
def test_an_exams_time_does_not_grow_with_the_presses_its_script_holds(tmp_path):
    """A file of 100 000 presses took 381 s: at every engine step the scripted trainee went over
    every press (to find where its script ends) and the emulated hand over every press (to find
    the ones under way). Both are now a lookup; the exam's time is its length's, not its script's.
    Measured side by side in one run: 2000 presses (the file cap) and 50 000 (past it, built here)."""
    few, many = _exam_seconds(2000, tmp_path), _exam_seconds(50_000, tmp_path)
    assert many < 2.5 * few + 2.0, f"2000 presses: {few:.1f} s, 50 000 presses: {many:.1f} s"
