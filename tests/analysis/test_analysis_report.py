import html
import json
import statistics

import numpy as np
import pytest

from robopatient.analysis import stats
from robopatient.cli import main


def _expected_trigger_times(synth):
    """Ramps of +0.05 N per sample from 1 N, 1 kHz: a target T is reached (T - 1) / 0.05
    samples after the ramp starts (at ONSET; female trial 5 ramps from sample 100, after a
    contact at the start; female trial 4 is flat)."""
    times = [(synth.ONSET + (t - 1) / 0.05) / 1000
             for t, p in zip(synth.MALE_TARGETS, synth.MALE_PEAKS) if p >= t]
    for i, t in enumerate(synth.FEMALE_TARGETS):
        if i != 3:
            times.append(((100 if i == 4 else synth.ONSET) + (t - 1) / 0.05) / 1000)
    return times


def test_known_answers_of_the_synthetic_study(study, analysis_config, tmp_path, capsys, synth,
                                              check_report):
    out = tmp_path / "report"
    assert main(["analyze", str(study), "--out", str(out), "--json",
                 "--config", str(analysis_config)]) == 0
    summary = json.loads(capsys.readouterr().out)
    choices = synth.MALE_CHOICES + synth.FEMALE_CHOICES  # pilot trials excluded
    pooled = summary["pooled"]
    assert pooled["agree_rate"] == pytest.approx(choices.count("1") / 20)
    assert pooled["disagree_rate"] == pytest.approx(choices.count("0") / 20)
    assert pooled["no_answer_rate"] == pytest.approx(choices.count("n") / 20)
    female_max = [1.0 if i == 3 else p for i, p in enumerate(synth.FEMALE_PEAKS)]
    assert summary["mean_max_force_n"] == {"male": pytest.approx(np.mean(synth.MALE_PEAKS)),
                                           "female": pytest.approx(np.mean(female_max))}
    assert summary["median_trigger_time_s"] == pytest.approx(
        statistics.median(_expected_trigger_times(synth)))
    male = summary["sessions"]["S1_Male"]
    assert male["no_answer_rate"] == pytest.approx(0.2) and male["pilot"] is False
    # window 4 (from the config): first 1 1 0 n -> 2/3, last 0 0 1 n -> 1/3
    assert male["first_agree_rate_answered"] == pytest.approx(2 / 3)
    assert male["last_agree_rate_answered"] == pytest.approx(1 / 3)
    assert summary["sessions"]["S1_Male_Pilot"]["pilot"] is True
    assert [(u["session"], u["trial"]) for u in summary["unreached"]] == [("S1_Female", 4),
                                                                          ("S1_Male", 3)]
    assert json.loads((out / "summary.json").read_text())["pooled"] == pooled
    check_report(out)


def test_report_states_every_test_and_its_assumptions(study, analysis_config, tmp_path):
    out = tmp_path / "r"
    assert main(["analyze", str(study), "--out", str(out), "--config", str(analysis_config)]) == 0
    text = (out / "report.html").read_text(encoding="utf-8")
    for name in (stats.FISHER, stats.CHI2_UNIFORM, stats.KRUSKAL, stats.MANN_WHITNEY,
                 stats.WELCH, stats.WILCOXON, stats.CHI2_INDEPENDENCE):
        assert html.escape(name) in text and html.escape(stats.ASSUMPTIONS[name]) in text
    rows = (out / "tables" / "trials.csv").read_text().splitlines()
    assert len(rows) == 1 + 10 + 10 + 2
    assert (out / "tables" / "tests.csv").read_text().count("Fisher exact") >= 3


def test_truncated_file_is_a_clear_error_not_a_crash(study, tmp_path, capsys):
    trace = study / "S1" / "Female" / "T8 S1.txt"
    trace.write_text(trace.read_text()[:-9])  # the last line loses a column
    code = main(["analyze", str(study), "--out", str(tmp_path / "r")])
    err = capsys.readouterr()
    assert code == 2 and err.out == ""
    assert "robopatient analyze: " in err.err and "T8 S1.txt" in err.err
    assert not (tmp_path / "r").exists()  # nothing half-written
    assert main(["analyze", str(study), "--out", str(tmp_path / "r"), "--lenient"]) == 0
    assert "T8 S1.txt" in (tmp_path / "r" / "report.html").read_text()


def test_bad_config_is_a_clear_error(study, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[analysis]\nwindow = 3\n")
    assert main(["analyze", str(study), "--out", str(tmp_path / "r"), "--config", str(cfg)]) == 2
    assert "analysis.window: unknown key" in capsys.readouterr().err


def test_only_familiarisation_sessions_give_a_report_without_figures(study, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["analyze", str(study / "S1" / "Male_Pilot"), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_main_trials"] == 0 and summary["n_pilot_sessions"] == 1
    assert "No main trials" in (out / "report.html").read_text()
