"""The whole reference study (../shared): speed, and the headline numbers against a simple
independent computation straight from the files (plain string parsing, no project code)."""

import json
import shutil
import statistics
import time
from collections import Counter, defaultdict

import pytest

from robopatient.cli import main


def _independent(study_data):
    counts = defaultdict(Counter)  # session -> choice counts
    maxima = defaultdict(list)  # voice -> trial maxima
    triggers = []
    unreached = 0
    for table in sorted(study_data.glob("S*/*/S* Exp T*.txt")):
        if table.parent.name.endswith("_Pilot"):
            continue
        voice = table.parent.name.lower()
        subject = table.name.split()[0]
        for line in table.read_text().splitlines()[1:]:
            trial, target, _, _, _, choice = line.split()
            counts[f"{subject}_{table.parent.name}"][choice] += 1
            lines = (table.parent / f"T{trial} {subject}.txt").read_text().splitlines()[1:]
            samples = [(float(a), float(b)) for a, b in (x.split() for x in lines)]
            maxima[voice].append(max(f for _, f in samples))
            hit = next((t for t, f in samples if f >= float(target)), None)
            if hit is None:
                unreached += 1
            else:
                triggers.append(hit - samples[0][0])
    return counts, maxima, triggers, unreached


@pytest.fixture(scope="module")
def shared_run(study_data, test_output):
    out = test_output / "analysis-shared"
    shutil.rmtree(out, ignore_errors=True)  # analyze refuses a non-empty folder: a re-run starts clean
    start = time.perf_counter()
    code = main(["analyze", str(study_data), "--out", str(out), "--json"])
    elapsed = time.perf_counter() - start
    return code, elapsed, out, json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def independent(study_data):
    return _independent(study_data)


def test_full_study_in_under_a_minute(shared_run):
    code, elapsed, _, summary = shared_run
    assert code == 0
    assert summary["n_sessions"] == 10 and summary["n_main_trials"] == 1200
    assert elapsed < 60, f"analysis took {elapsed:.1f} s"


def test_headline_numbers_match_an_independent_computation(shared_run, independent):
    counts, maxima, triggers, unreached = independent
    summary = shared_run[3]
    total = sum(counts.values(), Counter())
    n = sum(total.values())
    assert n == 1200
    pooled = summary["pooled"]
    assert pooled["agree_rate"] == pytest.approx(total["1"] / n)
    assert pooled["disagree_rate"] == pytest.approx(total["0"] / n)
    assert pooled["no_answer_rate"] == pytest.approx(total["n"] / n)
    for voice in ("male", "female"):
        assert summary["mean_max_force_n"][voice] == pytest.approx(statistics.mean(maxima[voice]))
    assert summary["median_trigger_time_s"] == pytest.approx(statistics.median(triggers))
    assert len(summary["unreached"]) == unreached == 16  # as ../shared/README.md says
    for session, c in counts.items():
        got = summary["sessions"][session]
        k = sum(c.values())
        assert (got["agree_rate"], got["disagree_rate"], got["no_answer_rate"]) == pytest.approx(
            (c["1"] / k, c["0"] / k, c["n"] / k)), session


def test_shared_report_is_complete(shared_run, check_report):
    out = shared_run[2]
    check_report(out)
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "Data-quality warnings" in text and "never leaves the floor" in text
    assert "shorter than" in text  # the 2800-sample traces
