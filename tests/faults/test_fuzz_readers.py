"""Fuzzing every reader of files from users and folders: valid files mutated byte by byte and
hostile values planted in their structure (deep nesting, nan/inf, 1e999, huge integers, wrong
types, huge strings). Each reader must succeed or raise the user error (RobopatientError: one
line naming the file), never anything else, within bounded time and memory; the wire decoder
must never raise at all. About a minute and a half on a 2-core machine (hypothesis, derandomised in CI)."""

from __future__ import annotations

import json
import os
import re
import resource
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robopatient.errors import RobopatientError

EXAMPLES = 60  # per reader
DATA = Path(__file__).resolve().parents[2] / "host" / "robopatient" / "data"

# ------------------------------------------------------------------ the readers and their seeds


def _case(path: Path) -> Any:
    from robopatient.teaching.cases import load_case
    return load_case(path)


def _trainee(path: Path) -> Any:
    from robopatient.config import TeachingConfig
    from robopatient.teaching.abdomen import AbdomenMap
    from robopatient.teaching.scripted_trainee import load_trainee
    return load_trainee(path, AbdomenMap.from_config(TeachingConfig().abdomen))


def _config(path: Path) -> Any:
    from robopatient.config import load_config
    return load_config(path)


def _participant(path: Path) -> Any:
    from robopatient.learning.participants import load_participant
    return load_participant(path)


def _prior(path: Path) -> Any:
    from robopatient.learning.prior import load_prior
    return load_prior(path)


def _profile(path: Path) -> Any:
    from robopatient.teaching.voice_profile import load_profile
    return load_profile(path)


def _in_folder(name: str, reader: Callable[[Path], Any]) -> Callable[[Path], Any]:
    def read(path: Path) -> Any:
        folder = path.parent / "folder"
        folder.mkdir(exist_ok=True)
        os.replace(path, folder / name)
        return reader(folder)
    return read


def _session_meta(folder: Path) -> Any:
    from robopatient.session import create, logs
    meta = logs.read_meta(folder)
    return create.load_session_config(meta)


def _exam_meta(folder: Path) -> Any:
    from robopatient.teaching import exam_log
    exam_log.read_meta(folder)
    return exam_log.list_exams(folder.parent, recover=False)


def _debrief(folder: Path) -> Any:
    from robopatient.teaching import exam_log
    return exam_log.load_debrief(folder)


def _checkpoint(path: Path) -> Any:
    from robopatient.session import checkpoint
    return checkpoint.load(path)


def _trace(path: Path) -> Any:
    from robopatient import reference_format
    return reference_format.read_trace(path)


EXAM_JSON = (b'{"schema": "robopatient.exam/1", "trainee": "t", "mode": "practice", "case": {"name": "normal"}, '
             b'"created": "2026-01-01T10:00:00", "host": {"node": "k"}}')


def _records(folder: Path) -> Any:
    """An exam's debrief as the records read it: xAPI statements and the trainee index's row."""
    from robopatient.config import XapiConfig
    from robopatient.records import trainee_index, xapi
    (folder / "exam.json").write_bytes(EXAM_JSON)
    trainee_index.read_exam(folder)
    return xapi.exam_statements(folder, XapiConfig(endpoint="http://127.0.0.1:9/xAPI/"))


def _analysis_session(folder: Path) -> Any:
    from robopatient.analysis.loading import load_session_folder
    return load_session_folder(folder)


def _cohort(folder: Path) -> Any:
    from robopatient.teaching.cli_bench import cohort_report
    (folder / "cohort.json").write_text('{"seed": 1, "elapsed_s": 10}')
    return cohort_report(str(folder))


def _bank(path: Path) -> Any:
    from robopatient.audio.bank import load_manifest_bank
    return load_manifest_bank(path)


def _sound(path: Path) -> Any:
    from robopatient.audio.bank import read_wav
    return read_wav(path)


def _seed_sound() -> bytes:
    import io

    import soundfile as sf
    buf = io.BytesIO()
    sf.write(buf, (0.3 * np.sin(np.arange(800) / 5.0)).astype(np.float32), 8000, format="WAV")
    return buf.getvalue()


def _face(folder: Path) -> Any:
    from robopatient.face.pack import FacePack
    (folder / "1.png").write_bytes((folder / "0.png").read_bytes())
    pack = FacePack(folder)
    return pack.frame(1)


def _seed_face() -> bytes:
    from PySide6.QtCore import QBuffer, QIODevice
    from PySide6.QtGui import QColor, QImage
    img = QImage(12, 10, QImage.Format.Format_ARGB32)
    img.fill(QColor(200, 120, 90))
    buf = QBuffer()
    buf.open(QIODevice.OpenModeFlag.WriteOnly)
    img.save(buf, "PNG")
    return bytes(buf.data())


def _seed_prior() -> bytes:
    from robopatient.config import LearningConfig
    from robopatient.learning.prior import Member, build_prior
    c = LearningConfig()
    table = np.full((4, 4, 4), 0.3)
    table[:, 1, :] = 0.8
    prior = build_prior([Member("A", "male", ("A_male",), None, table)],
                        ((5.0, 10.0, 15.0, 20.0), tuple(c.amplitudes), tuple(c.pitches)))
    return json.dumps(prior.to_dict()).encode()


def _seed_session() -> bytes:
    from robopatient.config import Config, config_to_dict
    from robopatient.session import logs
    return json.dumps({"schema": logs.SCHEMA, "participant": "P1", "voices": ["male"],
                       "plan": [{"seq": 1, "voice": "male", "phase": "main", "trial": 1, "block": 1,
                                 "target_n": 10.0, "track": 1}],
                       "seeds": {"entropy": 1}, "config": config_to_dict(Config())}).encode()


def _seed_checkpoint() -> bytes:
    from robopatient.session import checkpoint
    return checkpoint.dumps({"format": 2, "position": (0, 1), "agents": {"male": {"alpha": np.ones(16)}},
                             "raw": b"\x00\x01", "k": {1: [1.5, None, "x"]}})


def _seed_participant() -> bytes:
    found = sorted((Path(os.environ.get("ROBOPATIENT_SHARED", "/work/shared")) / "data" / "participants")
                   .glob("*.json"))
    if not found:
        pytest.skip("the shared participant files are not here (set ROBOPATIENT_SHARED)")
    return found[0].read_bytes()


READERS: dict[str, tuple[Callable[[Path], Any], Callable[[], bytes]]] = {
    "case": (_case, lambda: (DATA / "cases" / "appendicitis.toml").read_bytes()),
    "trainee": (_trainee, lambda: b'answer = "right_iliac"\n[[press]]\nregion = "umbilical"\nforce_n = 5.0\n'
                                  b'hold_s = 1.0\n[[press]]\nu = 0.2\nv = 0.8\nforce_n = 12\n'),
    "config": (_config, lambda: b'[session]\nvoices = ["male"]\ntrials_per_voice = 5\n[learning]\n'
                                b'agent = "thompson"\n[signal]\ndead_band_n = 0.3\n'),
    "participant": (_participant, _seed_participant),
    "prior": (_prior, _seed_prior),
    "profile": (_profile, lambda: json.dumps(__import__("robopatient.teaching.voice_profile", fromlist=["x"])
                                             .preset("male").to_dict()).encode()),
    "session.json": (_in_folder("session.json", _session_meta), _seed_session),
    "exam.json": (_in_folder("exam.json", _exam_meta),
                  lambda: b'{"schema": "robopatient.exam/1", "pid": 1, "trainee": "t", "mode": "practice", '
                          b'"case": {"name": "normal"}, "created": "2026-01-01T10:00:00"}'),
    "debrief.json": (_in_folder("debrief.json", _debrief),
                     lambda: b'{"score": 80, "coverage": {"fraction": 0.5}, "answer": {"correct": true}}'),
    "checkpoint": (_checkpoint, _seed_checkpoint),
    "trace": (_trace, lambda: b"Time LC_1 LC_2 LC_3 LC_4\n0 1 2 3 4\n0.001 1.5 2 3 4\n0.002 1 2 3.5 4\n"),
    "records debrief.json": (_in_folder("debrief.json", _records),
                             lambda: b'{"score": 62.5, "verdict": "fail", "duration_s": 41.2, "finished": '
                                     b'"2026-01-01T10:01:00", "checklist": [{"id": "force_safe", "passed": false, '
                                     b'"critical": true, "detail": "Too hard"}], "answer": {"named": "rif"}}'),
    "analysis session.json": (_in_folder("session.json", _analysis_session), _seed_session),
    "cohort exams.jsonl": (_in_folder("exams.jsonl", _cohort),
                           lambda: b'{"trainee": "n1", "group": "novice", "case": "normal", "score": 50.0, '
                                   b'"verdict": "fail", "checklist": [{"id": "safe", "passed": false, "credit": 0}]}\n'
                                   b'{"trainee": "e1", "group": "expert", "case": "normal", "score": 90.0, '
                                   b'"verdict": "pass", "checklist": [{"id": "safe", "passed": true, "credit": 1}]}\n'),
    "sound bank manifest": (_bank, lambda: b'schema = "robopatient.bank/1"\nname = "x"\nlevel = "voice"\n'
                                           b'[voices]\nmale = ["a.wav", "b.wav"]\n'),
    "sound file": (_sound, _seed_sound),
    "face frame": (_in_folder("0.png", _face), _seed_face),
}

# ------------------------------------------------------------------ hostile inputs

HOSTILE = ["nan", "inf", "-inf", "1e999", str(10 ** 40), "-1", "0", '""', '"x"', "true", "[]", "{}",
           "[" * 5000 + "]" * 5000, '"' + "A" * 100_000 + '"', "null", '"\\u0000"', "[1, [2, [3]]]"]
TOML_HOSTILE = [h for h in HOSTILE if h not in ("null", "{}", "1e999")] + ["1979-05-27", "{a = 1}", "'''x'''"]


@st.composite
def mutated(draw, seed: bytes) -> bytes:
    """The seed with a few byte-level edits: flips, inserts, deletions, a cut, a repeat."""
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "cut", "repeat"]))
        i = draw(st.integers(0, max(len(data) - 1, 0)))
        if op == "flip" and data:
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=16) | st.sampled_from(
                [b"[", b"{", b'"', b"\n", b"\xff", b"\\", b"=", b",", b"]]", b"\x00"]))
        elif op == "delete":
            del data[i:i + draw(st.integers(1, 32))]
        elif op == "cut":
            del data[i:]
        elif op == "repeat":
            data[i:i] = data[i:i + draw(st.integers(1, 64))] * draw(st.integers(1, 50))
    return bytes(data)


@st.composite
def planted(draw, seed: bytes, toml: bool) -> bytes:
    """A hostile value planted where the seed has a value (JSON) or a key = value line (TOML)."""
    text = seed.decode("utf-8", "replace")
    pool = TOML_HOSTILE if toml else HOSTILE
    pattern = r"(?m)^(\s*[\w.]+\s*=\s*)(.+)$" if toml else r'([:\[,]\s*)("[^"]*"|-?[\d.eE+-]+|true|false|null)'
    for _ in range(draw(st.integers(1, 3))):
        spots = list(re.finditer(pattern, text))
        if not spots:
            break
        m = draw(st.sampled_from(spots))
        text = text[:m.start(2)] + draw(st.sampled_from(pool)) + text[m.end(2):]
    return text.encode("utf-8", "surrogatepass")


# ------------------------------------------------------------------ the test

SETTINGS = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=bool(os.environ.get("CI")),
                    suppress_health_check=list(HealthCheck))


def _check(reader: Callable[[Path], Any], path: Path, data: bytes) -> None:
    for leftover in list(path.parent.iterdir()):  # a fresh file (or folder) for each input
        if leftover.is_dir():
            for p in leftover.iterdir():
                p.unlink()
        else:
            leftover.unlink()
    path.write_bytes(data)
    t0 = time.perf_counter()
    try:
        reader(path)
    except RobopatientError as exc:
        assert str(exc) and "\n" not in str(exc).strip(), repr(exc)  # one line for the user
    assert time.perf_counter() - t0 < 10.0, f"{len(data)} bytes took {time.perf_counter() - t0:.1f} s"


@pytest.mark.parametrize("name", sorted(READERS))
def test_every_reader_gives_success_or_the_user_error_for_hostile_input(name, tmp_path):
    reader, seed_of = READERS[name]
    seed = seed_of()
    path = tmp_path / "input" / f"file{Path(name).suffix or '.dat'}"
    path.parent.mkdir()
    _check(reader, path, seed)  # the seed itself is read
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    toml = name in ("case", "trainee", "config", "sound bank manifest")
    binary = name in ("checkpoint", "sound file", "face frame")
    strategy = mutated(seed) if binary else st.one_of(mutated(seed), planted(seed, toml))

    @SETTINGS
    @given(strategy)
    def fuzz(data: bytes) -> None:
        _check(reader, path, data)

    fuzz()
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    assert grown_mb < 512, f"{name}: peak memory grew by {grown_mb:.0f} MB"


@SETTINGS
@given(st.data())
def test_the_wire_decoder_never_raises_on_mutated_frames(data):
    from robopatient.protocol.frames import Frame, Sample, encode
    from robopatient.protocol.stream import StreamDecoder
    stream = b"".join(encode(Sample(seq=i, t_us=1000 * i, counts=(i, -i, 7, 8))) for i in range(20))
    wire = data.draw(mutated(stream))
    frames = StreamDecoder().feed(wire)
    assert all(isinstance(f, Frame) for f in frames) and len(frames) <= wire.count(b"\0")  # one per delimiter
