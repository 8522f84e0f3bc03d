import shutil

import numpy as np
import pytest

from robopatient import reference_format as rf
from robopatient.analysis.loading import (
    AGREE,
    DISAGREE,
    NO_ANSWER,
    LoadError,
    load_paths,
    load_reference_folder,
    load_session_folder,
)


def test_reference_study_loads_onto_the_model(study):
    sessions = load_paths([study])
    assert [s.id for s in sessions] == ["S1_Female", "S1_Male", "S1_Male_Pilot"]
    male = sessions[1]
    assert (male.participant, male.voice, male.pilot) == ("S1", "male", False)
    assert sessions[2].pilot and sessions[2].voice == "male"
    assert [t.choice for t in male.trials[:4]] == [AGREE, AGREE, DISAGREE, NO_ANSWER]
    assert [t.trial for t in male.trials] == list(range(1, 11))
    assert male.trials[0].amplitude == pytest.approx(1.0)
    assert male.trials[1].amplitude == pytest.approx(1 / 3, rel=1e-4)
    assert male.trials[1].trace.force_n.size == 2800  # the short one
    assert male.trials[0].trace.force_n.max() == 20.0


def test_sessions_sort_numerically(tmp_path, synth):
    for k in (10, 2):
        synth.write_voice(tmp_path, k, "Male", [(1, 5, 1, 1.0, 0.7, "1")],
                          {1: synth.ramp(500, 10, 9)})
    assert [s.id for s in load_paths([tmp_path])] == ["S2_Male", "S10_Male"]


def test_truncated_table_is_an_error_naming_the_file(study):
    table = study / "S1" / "Male" / "S1 Exp T10.txt"
    text = table.read_text()
    table.write_text(text[: text.rindex("\n", 0, len(text) - 1) + 20])  # cut inside the last row
    with pytest.raises(rf.ReferenceFormatError) as e:
        load_paths([study])
    assert "S1 Exp T10.txt" in str(e.value) and "truncated" in str(e.value)


def test_table_with_fewer_rows_than_its_name_is_an_error(study):
    table = study / "S1" / "Male" / "S1 Exp T10.txt"
    lines = table.read_text().splitlines(keepends=True)
    table.write_text("".join(lines[:-1]))  # cut at a line boundary: every row still parses
    with pytest.raises(LoadError, match=r"T10\.txt: 9 trial rows, but the file name says 10"):
        load_reference_folder(study / "S1" / "Male")


def test_duplicate_trial_number_is_an_error(tmp_path, synth):
    d = synth.write_voice(tmp_path, 3, "Male", [(1, 5, 1, 1.0, 0.7, "1"), (1, 5, 1, 1.0, 0.7, "0")],
                    {1: synth.ramp(500, 10, 9)})
    with pytest.raises(LoadError, match="trial 1 appears twice"):
        load_reference_folder(d)


def test_truncated_trace_is_an_error_naming_the_file(study):
    trace = study / "S1" / "Male" / "T5 S1.txt"
    text = trace.read_text()
    trace.write_text(text[: len(text) // 2 + 7])  # cut in the middle of a line
    with pytest.raises(rf.ReferenceFormatError) as e:
        load_paths([study])
    assert "T5 S1.txt" in str(e.value)


def test_lenient_keeps_the_trial_and_warns(study):
    trace = study / "S1" / "Male" / "T5 S1.txt"
    trace.write_text(trace.read_text()[:5000] + "0.12")
    (study / "S1" / "Male" / "T6 S1.txt").unlink()
    male = [s for s in load_paths([study], strict=False) if s.id == "S1_Male"][0]
    assert male.trials[4].trace is None and male.trials[5].trace is None
    assert male.trials[4].choice == AGREE  # the answer is not lost
    assert len(male.load_warnings) == 2
    assert "T5 S1.txt" in male.load_warnings[0] and "T6 S1.txt: trace file is missing" in \
        male.load_warnings[1]


def test_missing_trace_is_an_error_when_strict(study):
    (study / "S1" / "Female" / "T3 S1.txt").unlink()
    with pytest.raises(LoadError, match=r"T3 S1\.txt: trace file is missing"):
        load_paths([study])


def test_folder_without_sessions_is_an_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(LoadError, match="no sessions found"):
        load_paths([tmp_path / "empty"])
    with pytest.raises(LoadError, match="not a folder"):
        load_paths([tmp_path / "nowhere"])


def test_the_same_folder_twice_counts_once_but_a_copy_is_an_error(study, tmp_path):
    assert len(load_paths([study, study / "S1" / "Male"])) == 3
    assert len(load_paths([study / "S1" / "Male" / "S1 Exp T10.txt"])) == 1  # a table file
    shutil.copytree(study / "S1" / "Male", tmp_path / "copy" / "Male")
    with pytest.raises(LoadError, match="session S1_Male is also in"):
        load_paths([study, tmp_path / "copy"])


# --------------------------------------------------------------------------- session folders


def _session_rows():
    rows = [{"trial": 1, "voice": "male", "block": "familiarisation", "target_n": 5, "track": 1,
             "amplitude": 1, "pitch": 0.7, "answer": "agree"}]
    answers = ["agree", "disagree", "", "agree"]
    rows += [{"trial": n, "voice": "male" if n < 4 else "female", "block": 1, "target_n": 10,
              "track": 2, "amplitude": 1 / 3, "pitch": 1.1, "answer": answers[n - 2]}
             for n in range(2, 6)]
    return rows


def test_session_folder_adapter(tmp_path, synth):
    forces = {n: synth.ramp(400, 40, 12 + n, slope_per_sample=0.5) for n in range(1, 6)}
    folder = synth.write_session_folder(tmp_path / "p7-2025", "P7", _session_rows(), forces)
    sessions = load_session_folder(folder)
    ids = sorted(s.id for s in sessions)
    assert ids == ["P7_Female", "P7_Male", "P7_Male_Pilot"]
    male = [s for s in sessions if s.id == "P7_Male"][0]
    assert [t.choice for t in male.trials] == [AGREE, DISAGREE]
    female = [s for s in sessions if s.id == "P7_Female"][0]
    assert [t.choice for t in female.trials] == [NO_ANSWER, AGREE]
    tr = male.trials[0].trace  # the palpation window, time from its first sample
    assert tr.time_s[0] == 0.0 and tr.time_s[1] == pytest.approx(1 / 80)
    assert tr.force_n.max() == pytest.approx(14.0)
    # load_paths finds it by its session.json, beside reference-format folders.
    assert sorted(s.id for s in load_paths([tmp_path])) == ids


@pytest.mark.parametrize("edit, message", [
    (lambda f: f.joinpath("trials.csv").write_text(
        f.joinpath("trials.csv").read_text().replace("disagree", "maybe")),
     r"trials\.csv: line 4: answer 'maybe' is not one of agree, disagree, none"),
    (lambda f: f.joinpath("trials.csv").write_text(
        f.joinpath("trials.csv").read_text().replace("target_n", "target")),
     r"trials\.csv: line 1: expected the header"),
    (lambda f: f.joinpath("samples", "002-1.csv").write_text("t,filtered_n\n0,1\n"),
     r"002-1\.csv: line 1: expected columns seq,t_device_s"),
    (lambda f: f.joinpath("samples", "002-1.csv").write_text(
        f.joinpath("samples", "002-1.csv").read_text()[:200]),
     r"002-1\.csv: samples do not parse"),
    (lambda f: f.joinpath("session.json").write_text("{not json"),
     r"session\.json: cannot read"),
    (lambda f: f.joinpath("trials.csv").write_bytes(b"trial,voice\n\xff\xfe\n"),
     r"trials\.csv: not UTF-8 text"),
])
def test_session_folder_bad_input_names_the_file(tmp_path, synth, edit, message):
    forces = {n: synth.ramp(400, 40, 12 + n, slope_per_sample=0.5) for n in range(1, 6)}
    folder = synth.write_session_folder(tmp_path / "s", "P7", _session_rows(), forces)
    edit(folder)
    with pytest.raises(LoadError, match=message):
        load_session_folder(folder)


def test_session_folder_skips_invalid_attempts_and_a_half_written_row(tmp_path, synth):
    forces = {n: synth.ramp(400, 40, 12 + n, slope_per_sample=0.5) for n in range(1, 6)}
    folder = synth.write_session_folder(tmp_path / "s", "P7", _session_rows(), forces)
    text = folder.joinpath("trials.csv").read_text().splitlines()
    # Row 2 (male trial 2) becomes an invalid attempt; a crash left half of another row.
    fields = text[2].split(",")
    fields[2] = "0"
    text[2] = ",".join(fields)
    folder.joinpath("trials.csv").write_text("\n".join(text) + "\n" + text[3][:20])
    male = [s for s in load_session_folder(folder) if s.id == "P7_Male"][0]
    assert [t.trial for t in male.trials] == [3]


def test_session_folder_participant_falls_back_to_the_folder_name(tmp_path, synth):
    folder = synth.write_session_folder(tmp_path / "visit-3", "", _session_rows()[:2],
                                  {1: np.full(50, 1.0), 2: np.full(50, 1.0)})
    assert {s.participant for s in load_session_folder(folder)} == {"visit-3"}
