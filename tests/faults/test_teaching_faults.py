"""Teaching-mode faults, as a user meets them: bad case, trainee, profile and config files through
`robopatient teach run` (a one-line error naming the file and the key, exit 2, nothing half-made
on disk), and a SIGKILL during a real-time exam (the next start says the exam was interrupted;
on disk: the exam folder with every fsync'd sample, marked interrupted.json)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robopatient.teaching import exam_log

GOOD_SITE = ('name = "t"\ntitle = "T"\nsummary = "s"\n[[site]]\nname = "a"\nregion = "right_iliac"\n'
             'spread_mm = [20.0, 20.0]\nonset_n = 3.0\ngain = 2.0\n')


def teach(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", "teach", *args], capture_output=True, text=True,
                          timeout=timeout)


def assert_refused(proc: subprocess.CompletedProcess, *words: str) -> None:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr and proc.stderr.startswith("robopatient teach run: ")
    for w in words:
        assert w in proc.stderr, proc.stderr


@pytest.mark.parametrize("text,words", [
    ("name = \n", ["not valid TOML"]),
    (GOOD_SITE.replace('region = "right_iliac"', 'region = "appendix"'),
     ["site[0].region", "allowed: right_hypochondrium"]),
    (GOOD_SITE.replace("gain = 2.0", "gain = 500.0"), ["site[0].gain", "out of range"]),
    ("colour = 1\n" + GOOD_SITE, ["colour: unknown key; allowed keys"]),
    (GOOD_SITE.replace('title = "T"\n', ""), ["title: missing"]),
    (b"\xff\xfe".decode("latin-1") + GOOD_SITE, ["cannot read the case file"]),
])
def test_bad_case_file_through_teach_run(tmp_path: Path, text, words):
    case = tmp_path / "bad.toml"
    case.write_bytes(text.encode("latin-1"))
    out = tmp_path / "exams"
    proc = teach("run", "--case", str(case), "--fast", "--out", str(out))
    assert_refused(proc, str(case), *words)
    assert not out.exists()  # nothing half-made


@pytest.mark.slow
def test_missing_case_file_and_unknown_case(tmp_path: Path):
    assert_refused(teach("run", "--case", str(tmp_path / "nope.toml"), "--fast", "--out", str(tmp_path / "x")),
                   "nope.toml", "cannot read the case file")
    assert_refused(teach("run", "--case", "appendix", "--fast", "--out", str(tmp_path / "x")),
                   "no such case; shipped cases: appendicitis")
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_bad_trainee_file(tmp_path: Path):
    f = tmp_path / "hand.toml"
    f.write_text('answer = "appendix"\n[[press]]\nregion = "umbilical"\nforce_n = 5\n')
    assert_refused(teach("run", "--case", "normal", "--trainee", str(f), "--fast", "--out", str(tmp_path / "x")),
                   str(f), "answer", "not a region")
    f.write_text('[[press]]\nregion = "umbilical"\nforce_n = -5\n')
    assert_refused(teach("run", "--case", "normal", "--trainee", str(f), "--fast", "--out", str(tmp_path / "x")),
                   "press[0].force_n")
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_bad_voice_profile_and_config(tmp_path: Path):
    profile = tmp_path / "female.json"
    profile.write_text(json.dumps({"schema": "robopatient.voice_profile/1", "voice": "female",
                                   "points": [{"pain": 20, "amplitude": 3.0, "pitch": 1.0}]}))
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[teaching]\nprofiles = {{female = "{profile}"}}\n')
    out = tmp_path / "x"
    assert_refused(teach("run", "--case", "normal", "--config", str(cfg), "--fast", "--out", str(out)),
                   str(profile), "points[0].amplitude")
    cfg.write_text('[teaching]\nvoice = "robot"\n')
    assert_refused(teach("run", "--case", "normal", "--config", str(cfg), "--fast", "--out", str(out)),
                   "teaching.voice", "'robot'", "voices: male, female")
    cfg.write_text("[teaching]\nlevels = [50.0, 40.0, 70.0]\n")
    assert_refused(teach("run", "--case", "normal", "--config", str(cfg), "--fast", "--out", str(out)),
                   "teaching.levels", "increasing")
    cfg.write_text('[teaching.abdomen]\nhead_edge = "+y"\npatient_right = "-y"\n')
    assert_refused(teach("run", "--case", "normal", "--config", str(cfg), "--fast", "--out", str(out)),
                   "perpendicular")
    assert not out.exists()


@pytest.mark.slow
def test_bad_replay_trace(tmp_path: Path):
    trace = tmp_path / "trace.txt"
    trace.write_text("Time LC_1 LC_2 LC_3 LC_4\n0 1 1 1 1\n0.001 1 1 x 1\n")
    assert_refused(teach("run", "--case", "normal", "--source", "replay", "--path", str(trace), "--fast",
                         "--out", str(tmp_path / "x")), str(trace), "do not parse")
    assert not (tmp_path / "x").exists()


@pytest.mark.crash
def test_sigkill_during_a_real_time_exam(tmp_path: Path):
    out = tmp_path / "exams"
    proc = subprocess.Popen([sys.executable, "-m", "robopatient", "teach", "run", "--case", "appendicitis",
                             "--trainee", "systematic", "--audio", "none", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()
    assert first.startswith("EXAM "), proc.stderr.read()
    folder = Path(first.split(" ", 1)[1].strip())
    # wait until samples of the examination reached the disk (the tare takes 2 s), then kill
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (folder / exam_log.SAMPLES).read_bytes().count(b"\n") < 300:
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    proc.stdout.close()
    proc.stderr.close()
    on_disk = (folder / exam_log.SAMPLES).read_bytes()
    whole = on_disk[: on_disk.rfind(b"\n") + 1].count(b"\n") - 1
    assert whole >= 299 and not (folder / exam_log.DEBRIEF).exists()
    # what the user sees at the next start: the exam named as interrupted, then a new exam
    again = teach("run", "--case", "normal", "--trainee", "careless", "--fast", "--out", str(out))
    assert again.returncode == 0, again.stderr
    lines = again.stdout.splitlines()
    assert lines[0].startswith("EXAM ") and lines[1] == f"earlier exam interrupted, kept and marked: {folder}"
    # what is on disk: the folder kept whole, marked, every fsync'd sample readable
    mark = json.loads((folder / exam_log.INTERRUPTED).read_text())
    assert mark["samples_kept"] == whole and "stopped during the exam" in mark["reason"]
    assert len(exam_log.read_exam_samples(folder)["seq"]) == whole
    assert exam_log.read_meta(folder)["case"]["name"] == "appendicitis"
    rows = {r["folder"]: r["status"] for r in exam_log.list_exams(out)}
    assert rows[str(folder)] == "interrupted" and sorted(rows.values()) == ["finished", "interrupted"]


# a virtual clock (inline writes) and the real clock (writer thread)
@pytest.mark.parametrize("clock", ["--fast", "--audio=none"])
def test_disk_full_during_an_exam_is_shown_and_what_was_written_stays(tmp_path: Path, monkeypatch, capsys, clock):
    """ENOSPC injected at the log's write boundary (records.durable.append_durable) after the exam
    has written some samples: `teach run` says so and exits 1; the folder keeps its samples."""
    import errno

    from robopatient import cli
    from robopatient.records import durable
    real = durable.append_durable
    calls = {"n": 0}

    def filling(path, data, fsync=True):
        calls["n"] += 1
        if calls["n"] > 8 and Path(path).name == exam_log.SAMPLES:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, data, fsync)

    monkeypatch.setattr(durable, "append_durable", filling)
    out = tmp_path / "exams"
    rc = cli.main(["teach", "run", "--case", "appendicitis", "--trainee", "systematic", clock, "--out", str(out)])
    text = capsys.readouterr()
    assert rc == 1, text
    assert "No space left on device" in text.out and "aborted" in text.out
    (folder,) = [p for p in out.iterdir() if exam_log.is_exam_folder(p)]
    assert not (folder / exam_log.DEBRIEF).exists()
    mark = json.loads((folder / exam_log.INTERRUPTED).read_text())
    assert "cannot write the exam log" in mark["reason"] and mark["samples_kept"] > 0
    assert len(exam_log.read_exam_samples(folder)["seq"]) == mark["samples_kept"]
