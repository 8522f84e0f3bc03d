"""Bad participant files and non-finite analysis input: a clear message naming the file; nothing
half-written; non-finite numbers never become data."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robopatient import reference_format as rf


def test_bad_participant_file_is_exit_2_naming_the_file_and_field(faults, tmp_path):
    bad = tmp_path / "S9_Male.json"
    bad.write_text(json.dumps({"schema": "robopatient.participant/1", "id": "S9_Male"}))
    res = faults.robopatient("session", "run", "--autopilot", bad, "--fast", "--out", tmp_path / "data")
    assert res.returncode == 2 and "S9_Male.json" in res.stderr and "field" in res.stderr, res.stderr
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    res = faults.robopatient("session", "run", "--autopilot", broken, "--fast", "--out", tmp_path / "data")
    assert res.returncode == 2 and "broken.json" in res.stderr
    assert not (tmp_path / "data").exists()


def _voice(root, subject=1, forces=None):
    d = root / f"S{subject}" / "Male"
    d.mkdir(parents=True)
    rows = [rf.TableRow(i, 5.0, 1, 1.0, 0.7, rf.parse_choice("1")) for i in (1, 2, 3)]
    rf.write_table(d / rf.table_name(subject, 3), rows)
    for i in (1, 2, 3):
        f = np.minimum(1.0 + 0.05 * np.clip(np.arange(3000) - 200, 0, None), 20.0)
        if forces and i in forces:
            f[forces[i][0]] = forces[i][1]
        rf.write_trace(d / rf.trace_name(i, subject), np.arange(3000) / 1000.0, f)
    return d


@pytest.mark.slow
def test_non_finite_values_in_analysis_input_exclude_the_trial_visibly(faults, tmp_path):
    _voice(tmp_path / "study", forces={2: (1000, np.inf), 3: (50, np.nan)})
    res = faults.robopatient("analyze", tmp_path / "study", "--out", tmp_path / "report", "--json")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["n_main_trials"] == 1 and summary["n_excluded_trials"] == 2
    assert any("T2 S1.txt: line 1002: inf is not a finite number" in w for w in summary["warnings"])
    assert any("T3 S1.txt: line 52: nan" in w for w in summary["warnings"])
    assert summary["median_trigger_time_s"] == 0.28  # the one finite trial's crossing, not the inf
    html = (tmp_path / "report" / "report.html").read_text()
    assert "2 trials excluded" in html


@pytest.mark.slow
def test_traces_without_an_experiment_table_are_named_as_skipped(faults, tmp_path):
    d = _voice(tmp_path / "study")
    orphan = tmp_path / "study" / "S2" / "Male"
    orphan.mkdir(parents=True)
    for p in d.glob("T* S1.txt"):
        (orphan / p.name).write_bytes(p.read_bytes())
    res = faults.robopatient("analyze", tmp_path / "study", "--out", tmp_path / "report", "--json")
    assert res.returncode == 0, res.stderr
    assert "S2/Male: skipped: 3 trial traces" in res.stderr and "experiment table" in res.stderr
    assert any("skipped" in w for w in json.loads(res.stdout)["warnings"])
    res = faults.robopatient("analyze", orphan, "--out", tmp_path / "report2")
    assert res.returncode == 2 and "no sessions found" in res.stderr and "skipped: 3 trial traces" in res.stderr
