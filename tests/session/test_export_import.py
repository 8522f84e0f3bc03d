"""Reference-format import and export (session.export) on the study's own files."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from robopatient import reference_format as rf
from robopatient.session import logs
from robopatient.session.export import ExportError, export_reference, import_reference


@pytest.mark.slow
def test_study_participant_round_trips_byte_for_byte(study_data, tmp_path):
    """Import S5 (both voices, main and practice), export it again: the study's files exactly."""
    folder = import_reference(study_data / "S5", tmp_path / "sessions")
    rows = logs.read_trials(folder).rows
    assert len(rows) == 2 * (6 + 120) and {r["phase"] for r in rows} == {"familiarisation", "main"}
    out = tmp_path / "export"
    tables = export_reference(folder, out)
    assert len(tables) == 4
    originals = sorted(p.relative_to(study_data) for p in (study_data / "S5").rglob("*.txt"))
    exported = sorted(p.relative_to(out) for p in out.rglob("*.txt"))
    assert exported == originals
    for rel in originals:
        assert (out / rel).read_bytes() == (study_data / rel).read_bytes(), rel


def test_export_cli_writes_the_tables(study_data, tmp_path):
    voice = tmp_path / "S6" / "Male_Pilot"
    shutil.copytree(study_data / "S6" / "Male_Pilot", voice)
    folder = import_reference(voice, tmp_path / "sessions")
    res = subprocess.run([sys.executable, "-m", "robopatient", "session", "export", str(folder), "--format",
                          "reference", "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    table = tmp_path / "out" / "S6" / "Male_Pilot" / "S6 Exp T6.txt"
    assert res.stdout.strip() == str(table)
    assert table.read_bytes() == (voice / "S6 Exp T6.txt").read_bytes()


def test_import_bad_input_is_a_clear_error(study_data, tmp_path):
    with pytest.raises(ExportError, match="no reference voice folders"):
        import_reference(tmp_path, tmp_path / "sessions")
    voice = tmp_path / "S7" / "Female_Pilot"
    shutil.copytree(study_data / "S7" / "Female_Pilot", voice)
    table = voice / "S7 Exp T6.txt"
    table.write_text("".join(table.read_text().splitlines(keepends=True)[:-1]))
    with pytest.raises(ExportError, match=r"S7 Exp T6\.txt: 5 rows but the name says 6"):
        import_reference(voice, tmp_path / "sessions")
    assert not (tmp_path / "sessions").exists() or not any((tmp_path / "sessions").iterdir())


def test_export_needs_a_participant_number(study_data, tmp_path):
    voice = tmp_path / "S6" / "Male_Pilot"
    shutil.copytree(study_data / "S6" / "Male_Pilot", voice)
    folder = import_reference(voice, tmp_path / "sessions")
    meta = (folder / logs.META).read_text().replace('"participant_number": 6', '"participant_number": null')
    (folder / logs.META).write_text(meta)
    with pytest.raises(ExportError, match="give --subject"):
        export_reference(folder, tmp_path / "out")
    export_reference(folder, tmp_path / "out", subject=9)
    assert rf.read_table(tmp_path / "out" / "S9" / "Male_Pilot" / "S9 Exp T6.txt")


def _pilot_session(study_data, tmp_path, subject: str, voice: str):
    src = tmp_path / subject / voice
    shutil.copytree(study_data / subject / voice, src)
    return import_reference(src, tmp_path / f"sessions_{subject}")


def test_export_refuses_a_non_empty_folder_and_force_replaces_it_whole(study_data, tmp_path):
    """A second export into the same folder neither overwrites nor mixes; --force replaces whole."""
    first = _pilot_session(study_data, tmp_path, "S6", "Male_Pilot")
    second = _pilot_session(study_data, tmp_path, "S7", "Female_Pilot")
    out = tmp_path / "out"
    export_reference(first, out, subject=1)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(ExportError, match="not empty.*--force"):
        export_reference(second, out, subject=1)
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    export_reference(second, out, subject=1, force=True)
    assert sorted(p.name for p in (out / "S1").iterdir()) == ["Female_Pilot"]
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name or ".old-" in p.name]


def test_a_failed_export_leaves_no_partial_folder(study_data, tmp_path, monkeypatch):
    folder = _pilot_session(study_data, tmp_path, "S6", "Male_Pilot")
    calls = []

    def fail_on_third(path, t, f, _real=rf.write_trace):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        _real(path, t, f)

    monkeypatch.setattr(rf, "write_trace", fail_on_third)
    with pytest.raises(OSError, match="No space"):
        export_reference(folder, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]

