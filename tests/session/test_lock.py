"""One writer per session folder (the two-process case is in tests/faults/test_session_folders.py)."""

from __future__ import annotations

import os

import pytest

from robopatient.records.lock import FolderInUse
from robopatient.session.logs import FOLDER_LOCK, recover


def test_an_open_engine_holds_its_folder_until_closed(tmp_path, helpers):
    engine, source, _ = helpers.virtual_session(helpers.short_config(), tmp_path, participants=())
    try:
        with pytest.raises(FolderInUse, match=rf"in use by process {os.getpid()}"):
            recover(engine.folder)
    finally:
        engine.close()
        source.close()
    recover(engine.folder)  # closed: free again
    with pytest.raises(FolderInUse):
        recover(engine.folder)  # ... and the resume above now holds it
    FOLDER_LOCK.release(engine.folder)
