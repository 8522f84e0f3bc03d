"""The session folder after a crash: what resume keeps, discards, and refuses (session.logs)."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest

from robopatient.session import logs
from robopatient.session.logs import SessionLogError, recover


@pytest.fixture(scope="module")
def done(tmp_path_factory, helpers) -> Path:
    """A finished 1-voice, 4-trial autopilot session folder (virtual clock)."""
    config = helpers.short_config(voices=["male"], familiarisation_trials=0, trials_per_voice=4,
                                  break_after_trial=0)
    engine, source, pilot = helpers.virtual_session(config, tmp_path_factory.mktemp("done"))
    engine.run_virtual(pilot)
    engine.close()
    source.close()
    return engine.folder


@pytest.fixture
def folder(done, tmp_path) -> Path:
    return Path(shutil.copytree(done, tmp_path / done.name))


def tree_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        h.update(str(p.relative_to(folder)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def lines(folder: Path) -> list[bytes]:
    return (folder / logs.TRIALS).read_bytes().splitlines(keepends=True)


def test_complete_session_has_nothing_to_resume(folder):
    point = recover(folder)
    assert point.next_position is None and point.discarded == [] and len(point.rows) == 4


def test_half_written_last_row_is_discarded_and_its_trial_redone(folder):
    rows = lines(folder)
    last = rows[-1]
    (folder / logs.TRIALS).write_bytes(b"".join(rows[:-1]) + last[: len(last) // 2])
    point = recover(folder)
    assert point.next_position == (3, 1) and len(point.rows) == 3
    assert lines(folder) == rows[:-1]  # the committed rows are untouched
    kept = {Path(p).name for p in point.discarded}
    assert {"trials-partial-line.txt", "samples-004-1.csv", "checkpoints-004-1.ckpt"} <= kept
    partial = next((folder / p) for p in point.discarded if p.endswith("trials-partial-line.txt"))
    assert partial.read_bytes() == last[: len(last) // 2]  # moved aside, never deleted
    assert not (folder / "samples" / "004-1.csv").exists()
    # The checkpoint resumed from is the one written with trial 3.
    assert point.state["position"] == [3, 1] and point.run == 2


def test_leftovers_of_an_attempt_that_never_committed_are_moved_aside(folder):
    rows = lines(folder)
    (folder / logs.TRIALS).write_bytes(b"".join(rows[:-1]))  # the crash came just before the row
    (folder / "samples" / "009-1.csv.tmp").write_bytes(b"half")
    point = recover(folder)
    assert point.next_position == (3, 1)
    names = sorted(Path(p).name for p in point.discarded)
    assert names == ["checkpoints-004-1.ckpt", "samples-004-1.csv", "samples-009-1.csv.tmp"]


def _edit_row(folder: Path, index: int, column: str, value: str) -> None:
    rows = lines(folder)
    fields = rows[index].decode().rstrip("\n").split(",")
    fields[logs.TRIAL_COLUMNS.index(column)] = value
    rows[index] = (",".join(fields) + "\n").encode()
    (folder / logs.TRIALS).write_bytes(b"".join(rows))


@pytest.mark.parametrize("damage, message", [
    (lambda f: (f / logs.TRIALS).write_bytes(b"".join(lines(f)[:2] + [b"1,2,3\n"] + lines(f)[3:])),
     r"trials\.csv: line 3: 3 fields, expected"),
    (lambda f: _edit_row(f, 2, "seq", "1"), r"line 3: expected trial 2 attempt 1, got trial 1"),
    (lambda f: _edit_row(f, 2, "target_n", "99.0"), r"line 3: target_n 99.0 differs from the plan"),
    (lambda f: _edit_row(f, 1, "valid", "yes"), r"line 2: valid 'yes' is not 0 or 1"),
    (lambda f: (f / "samples" / "002-1.csv").unlink(), r"002-1\.csv: missing: trials\.csv line 3"),
    (lambda f: (f / "samples" / "002-1.csv").write_bytes((f / "samples" / "002-1.csv").read_bytes()[:-300]),
     r"002-1\.csv: truncated or corrupt"),
    (lambda f: (f / "checkpoints" / "004-1.ckpt").write_bytes(b"\x80\x04garbage"),
     r"004-1\.ckpt: refused: a pickle stream"),
    (lambda f: (f / logs.TRIALS).write_bytes(b"seq,attempt\n"), r"trials\.csv: line 1: expected the header"),
    (lambda f: (f / logs.TRIALS).write_bytes(lines(f)[0][:10]), r"line 1: the header is incomplete"),
    (lambda f: (f / logs.META).write_text("{broken"), r"session\.json: cannot read"),
    (lambda f: (f / logs.META).unlink(), r"not a session folder: no session\.json"),
])
def test_corrupt_logs_stop_with_the_file_and_line_and_change_nothing(folder, damage, message):
    damage(folder)
    before = tree_digest(folder)
    with pytest.raises(SessionLogError, match=message):
        recover(folder)
    assert tree_digest(folder) == before


def test_imported_sessions_are_not_resumable(folder):
    meta = (folder / logs.META).read_text().replace('"schema"', '"imported_from": "x", "schema"', 1)
    (folder / logs.META).write_text(meta)
    with pytest.raises(SessionLogError, match="cannot be resumed"):
        recover(folder)


def test_half_written_event_line_is_moved_aside(folder):
    events = folder / logs.EVENTS
    good = events.read_bytes()
    events.write_bytes(good + b'{"t": 1.0, "ki')
    point = recover(folder)
    assert events.read_bytes() == good
    assert any(p.endswith("events-partial-line.txt") for p in point.discarded)
