"""The folder lock knows no engine: any kind of folder names the file it locks and what it holds."""

from __future__ import annotations

import json
import os

import pytest

from robopatient.records.lock import FolderInUse, FolderLock


def test_a_folder_lock_of_another_kind_refuses_a_second_writer_naming_the_holder(tmp_path):
    (tmp_path / "exam.json").write_text("{}")
    exam_lock = FolderLock("exam.json", "exam")
    exam_lock.acquire(tmp_path)
    try:
        assert json.loads((tmp_path / "exam.owner.json").read_text())["pid"] == os.getpid()
        with pytest.raises(FolderInUse, match=rf"exam folder in use by process {os.getpid()}") as refused:
            exam_lock.acquire(tmp_path)
        assert refused.value.folder == tmp_path.resolve() and refused.value.owner["pid"] == os.getpid()
    finally:
        exam_lock.release(tmp_path)
    assert not (tmp_path / "exam.owner.json").exists()
    exam_lock.acquire(tmp_path)  # released: free again
    exam_lock.release(tmp_path)
