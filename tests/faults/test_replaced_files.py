"""Files a command replaces (`learn prior --out`, `teach profile --out`): written atomically, so
a full disk leaves the earlier file byte-identical and the message names the path; and what the
command writes is what the program would accept when it reads the file back."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from robopatient.session import logs


def _fill(mount: Path) -> None:
    with open(mount / "filler", "wb") as f:
        left = shutil.disk_usage(mount).free
        while left > 0:
            try:
                left -= f.write(b"\1" * min(1 << 20, left))
            except OSError:
                break
        f.flush()
        os.fsync(f.fileno())
    for n in range(10_000):  # small files can still go inline in inodes: use those up too
        try:
            (mount / f"fill-{n}").write_bytes(b"\1" * 500)
        except OSError:
            break


def _refused_and_intact(res, path: Path, before: bytes) -> None:
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert str(path) in res.stderr and "No space left on device" in res.stderr, res.stderr
    assert path.read_bytes() == before  # the earlier file, whole
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


def test_learn_prior_over_an_existing_prior_on_a_full_disk_keeps_it(faults, participants_dir, small_fs):
    out = small_fs / "prior.json"
    first = faults.robopatient("learn", "prior", "--from", participants_dir, "--out", out)
    assert first.returncode == 0, first.stderr
    before = out.read_bytes()
    _fill(small_fs)
    _refused_and_intact(faults.robopatient("learn", "prior", "--from", participants_dir, "--out", out),
                        out, before)


def test_teach_profile_over_an_existing_profile_on_a_full_disk_keeps_it(faults, finished, small_fs):
    first = faults.robopatient("teach", "profile", "--from", finished, "--out", small_fs)
    assert first.returncode == 0, first.stderr
    before = (small_fs / "male.json").read_bytes()
    (small_fs / "male.json").write_bytes(before[:-1] + b" \n")  # an earlier, different profile
    before = (small_fs / "male.json").read_bytes()
    _fill(small_fs)
    _refused_and_intact(faults.robopatient("teach", "profile", "--from", finished, "--out", small_fs),
                        small_fs / "male.json", before)


def _session_with(folder: Path, edit) -> Path:
    meta = json.loads((folder / logs.META).read_text())
    edit(meta)
    (folder / logs.META).write_text(json.dumps(meta))
    return folder


@pytest.mark.parametrize("args, edit, words", [
    ((), lambda m: m["config"]["face"].update(intensity_per_n=float("nan")), "intensity_per_n"),
    ((), lambda m: m["config"]["face"].update(intensity_per_n=-5.0), "intensity_per_n"),
    (("--voices", "male,male!"), None, "would share this file"),
], ids=["nan-intensity", "negative-intensity", "voices-sharing-a-file"])
def test_teach_profile_refuses_what_teach_run_would_refuse_and_writes_nothing(faults, session_copy, tmp_path,
                                                                               args, edit, words):
    if edit:
        _session_with(session_copy, edit)
    out = tmp_path / "profiles"
    res = faults.robopatient("teach", "profile", "--from", session_copy, "--out", out, *args)
    assert res.returncode == 2 and "Traceback" not in res.stderr and words in res.stderr, res.stderr
    assert not out.exists()


def test_teach_profile_with_out_naming_a_file_is_refused(faults, finished, tmp_path):
    (tmp_path / "f").write_text("mine\n")
    res = faults.robopatient("teach", "profile", "--from", finished, "--out", tmp_path / "f")
    assert res.returncode == 2 and "not a folder" in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert (tmp_path / "f").read_text() == "mine\n"
