"""Face packs, sound banks and the session folders `analyze` reads, through the input gate: a
FIFO never blocks, a huge file or an image whose header claims a billion pixels is refused
before it is decoded, deep nesting is the user error; each names the file."""

from __future__ import annotations

import os
import struct
import threading
import zlib
from pathlib import Path

import pytest

from robopatient import files
from robopatient.errors import RobopatientError


def _in_time(fn, seconds: float = 30.0):
    """fn() in a thread (a FIFO opened for reading would block for ever): its error, raised here."""
    out: list = []

    def call():
        try:
            out.append((True, fn()))
        except BaseException as exc:  # re-raised in the test's thread
            out.append((False, exc))
    worker = threading.Thread(target=call, daemon=True)
    worker.start()
    worker.join(seconds)
    assert out, "blocked (a FIFO was opened for reading)"
    ok, value = out[0]
    if not ok:
        raise value
    return value


def _png(width: int, height: int) -> bytes:
    """A PNG whose header says width x height (one tiny compressed row: a decoder would allocate first)."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00" * 5)) + chunk(b"IEND", b""))


def _pack(tmp_path: Path, frame0: str) -> Path:
    pack = tmp_path / "pack"
    pack.mkdir()
    (pack / "1.png").write_bytes(_png(4, 4))
    if frame0 == "huge":
        with open(pack / "0.png", "wb") as f:
            f.truncate(files.LIMITS["image"] + 1)  # sparse: no disk space
    else:  # a pixel bomb: 100 000 x 100 000 pixels claimed by a 70-byte file
        (pack / "0.png").write_bytes(_png(100_000, 100_000))
    return pack


@pytest.mark.parametrize("frame0", ["huge", "pixel bomb"])
def test_a_hostile_face_frame_is_refused_naming_it(frame0, tmp_path):
    """(A FIFO or device as a frame is not listed as one: frames are regular files.)"""
    from robopatient.face.pack import FacePack, FacePackError
    with pytest.raises(FacePackError, match="0.png.*(more than|pixels)"):
        _in_time(lambda: FacePack(_pack(tmp_path, frame0)))


def test_a_fifo_as_a_sound_file_is_refused_not_waited_for(tmp_path):
    from robopatient.audio.bank import BankError, load_manifest_bank
    os.mkfifo(tmp_path / "a.wav")
    manifest = tmp_path / "bank.toml"
    manifest.write_text('schema = "robopatient.bank/1"\nname = "x"\nlevel = "voice"\n[voices]\nmale = ["a.wav"]\n')
    with pytest.raises(BankError, match="a.wav"):
        _in_time(lambda: load_manifest_bank(manifest))


@pytest.mark.parametrize("kind", ["deep", "fifo"])
def test_a_hostile_sound_bank_manifest_is_refused_naming_it(kind, tmp_path):
    from robopatient.audio.bank import BankError, load_manifest_bank
    manifest = tmp_path / "bank.toml"
    if kind == "deep":
        manifest.write_text('schema = "robopatient.bank/1"\nx = ' + "[" * 50_000 + "]" * 50_000 + "\n")
    else:
        os.mkfifo(manifest)
    with pytest.raises(BankError, match="bank.toml"):
        _in_time(lambda: load_manifest_bank(manifest))


@pytest.mark.parametrize("kind", ["deep", "link", "fifo"])
def test_analyze_refuses_a_hostile_session_json_naming_it(kind, tmp_path):
    from robopatient.analysis.loading import load_session_folder
    folder = tmp_path / "P1_20260101-100000"
    folder.mkdir()
    meta = folder / "session.json"
    if kind == "deep":
        meta.write_text("[" * 50_000 + "]" * 50_000)
    elif kind == "link":
        (tmp_path / "outside.json").write_text('{"participant": "mallory"}')
        meta.symlink_to(tmp_path / "outside.json")
    else:
        os.mkfifo(meta)
    with pytest.raises(RobopatientError, match="session.json"):
        _in_time(lambda: load_session_folder(folder))
