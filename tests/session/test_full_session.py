"""A full study session (2 voices x (6 + 120) trials) on the autopilot and the virtual clock,
then its folder read back, exported to the reference format and parsed back."""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from robopatient import reference_format as rf
from robopatient.config import Config
from robopatient.records.samples import read_samples
from robopatient.session import logs
from robopatient.session.export import export_reference, palpation_trace
from robopatient.session.schedule import build_plan

pytestmark = pytest.mark.realtime  # one whole study-length session (two voices, every block), its wall time bounded

PARTICIPANT = "S5"


@pytest.fixture(scope="module")
def session(tmp_path_factory, helpers, study_participants):
    # Participant 5 is odd: the male voice first, so the male file first (session order).
    if study_participants is not None:
        specs = [str(study_participants / f"S5_{v}.additive.json") for v in ("Male", "Female")]
    else:
        specs = ["parametric:male", "parametric:female"]
    config = Config()  # the study's protocol and the default (interactive PPO) agent
    engine, source, pilot = helpers.virtual_session(config, tmp_path_factory.mktemp("full"), PARTICIPANT, specs)
    t0 = time.perf_counter()
    engine.run_virtual(pilot)
    wall = time.perf_counter() - t0
    engine.close()
    source.close()
    print(f"\nfull autopilot session 2 x (6 + 120) on the virtual clock: {wall:.1f} s wall, "
          f"virtual {engine.clock.now():.0f} s, {pilot.presses} presses, {pilot.keys} keys "
          f"({'study participant S5 files' if study_participants else 'parametric participants'})")
    return engine.folder, wall, config, pilot


def rows_of(folder: Path) -> list[dict[str, str]]:
    return logs.read_trials(folder).rows


def test_runs_well_under_a_minute_and_ends_cleanly(session):
    folder, wall, _, pilot = session
    assert wall < 60.0
    end = [json.loads(line) for line in (folder / logs.EVENTS).read_text().splitlines()]
    assert end[-1]["kind"] == "state" and end[-1]["state"] == "end"
    assert pilot.presses == 252


def test_every_planned_trial_once_in_the_configured_order_and_blocks(session):
    folder, _, config, _ = session
    rows = rows_of(folder)
    plan = build_plan(config.session, PARTICIPANT)
    assert [int(r["seq"]) for r in rows] == list(range(1, 253)) and all(r["valid"] == "1" for r in rows)
    for r, t in zip(rows, plan):
        assert (r["voice"], r["phase"], int(r["trial"]), int(r["block"]), float(r["target_n"]), int(r["track"])) == \
               (t.voice, t.phase, t.trial, t.block, t.target_n, t.track)
    assert rows[0]["voice"] == "male" and rows[126]["voice"] == "female"  # participant 5: odd
    meta = logs.read_meta(folder)
    assert meta["voices"] == ["male", "female"] and meta["plan"] == [t.to_dict() for t in plan]
    for voice in ("male", "female"):
        main = [r for r in rows if r["voice"] == voice and r["phase"] == "main"]
        pairs = Counter((r["track"], r["target_n"]) for r in main)
        assert len(pairs) == 12 and set(pairs.values()) == {10}


def test_every_row_has_its_samples_and_the_sound_fired_on_the_crossing_frame(session):
    folder, _, config, _ = session
    for r in rows_of(folder):
        s = read_samples(folder / r["samples"])
        if "unreached" in r["flags"]:  # ready and the palpation window (6 s at 80 Hz); no select
            assert len(s["seq"]) == int(r["n_samples"]) >= 470 and set(s["phase"]) == {"ready", "palpate"}
            assert r["trigger_frame"] == "" and r["answer"] == "none"
            continue
        assert len(s["seq"]) == int(r["n_samples"]) >= 710  # 9 s at 80 Hz, ready to select
        assert set(s["phase"]) == {"ready", "palpate", "trigger", "select"}
        window = np.isin(s["phase"], ("palpate", "trigger"))
        hits = np.flatnonzero(window & (s["filtered_n"] >= float(r["target_n"])))
        assert int(s["seq"][hits[0]]) == int(r["trigger_frame"])
        assert s["filtered_n"][hits[0]] == pytest.approx(float(r["force_at_trigger_n"]), abs=1e-4)
        assert float(r["peak_n"]) == pytest.approx(s["filtered_n"][window].max(), abs=1e-4)
        # The study's overshoot: participants pressed far past the target.
        assert float(r["peak_n"]) >= 1.2 * float(r["target_n"])
        assert float(r["t_palpation_s"]) - float(r["t_ready_s"]) == pytest.approx(config.session.ready_s)
        assert 0.0 <= float(r["onset_delay_s"]) < 0.05  # the silent backend's block latency
        if r["answer"] != "none":
            t_select = float(r["t_palpation_s"]) + config.session.palpation_s
            assert t_select <= float(r["t_answer_s"]) < t_select + config.session.decision_s
            assert float(r["latency_s"]) == pytest.approx(float(r["t_answer_s"]) - float(r["onset_s"]))


def test_learning_only_on_main_trials_with_the_studys_rewards(session):
    folder, _, _, _ = session
    rows = rows_of(folder)
    fam = [r for r in rows if r["phase"] == "familiarisation"]
    assert all(r["learned"] == "0" and r["reward"] == "" for r in fam)
    assert {(r["amplitude"], r["pitch"]) for r in fam} == {("1.0", "1.0")}  # the recorded sound
    main = [r for r in rows if r["phase"] == "main" and "unreached" not in r["flags"]]
    reward = {"agree": 1.0, "disagree": 0.0, "none": 0.5}
    assert all(r["learned"] == "1" and float(r["reward"]) == reward[r["answer"]] for r in main)
    assert sum(r["updated"] == "1" for r in main) >= 200  # the interactive preset updates every trial
    assert all(len(r["probs"].split(";")) == 16 and abs(sum(map(float, r["probs"].split(";"))) - 1) < 1e-3
               for r in main)
    answers = Counter(r["answer"] for r in main)
    assert answers["agree"] and answers["disagree"] and answers["none"]  # no-answers happen too
    for r in rows:
        assert (folder / r["checkpoint"]).is_file()


def test_reference_export_parses_back_to_the_same_values(session, tmp_path):
    folder, _, _, _ = session
    tables = export_reference(folder, tmp_path)
    names = sorted(str(p.relative_to(tmp_path)) for p in tables)
    assert names == ["S5/Female/S5 Exp T120.txt", "S5/Female_Pilot/S5 Exp T6.txt",
                     "S5/Male/S5 Exp T120.txt", "S5/Male_Pilot/S5 Exp T6.txt"]
    rows = rows_of(folder)
    for table in tables:
        voice, pilot = table.parent.name.split("_")[0].lower(), table.parent.name.endswith("_Pilot")
        mine = [r for r in rows if r["voice"] == voice and (r["phase"] == "familiarisation") == pilot]
        back = rf.read_table(table)
        assert [(b.trial, b.target_n, b.track, b.choice) for b in back] == \
               [(int(r["trial"]), float(r["target_n"]), int(r["track"]), r["answer"]) for r in mine]
        assert all(b.amplitude == pytest.approx(float(r["amplitude"]), rel=1e-4) and
                   b.pitch == pytest.approx(float(r["pitch"]), rel=1e-4) for b, r in zip(back, mine))
        for r in mine[:: 17]:
            trace = rf.read_trace(table.parent / rf.trace_name(int(r["trial"]), 5))
            t, f = palpation_trace(read_samples(folder / r["samples"]), 0)
            assert trace.time_s[0] == 0.0 and np.diff(trace.time_s) == pytest.approx(0.001, abs=1e-9)
            assert trace.time_s[-1] == pytest.approx(t[-1], abs=0.001)
            assert np.abs(trace.force_n - np.interp(trace.time_s, t, f)).max() <= 0.0051


def test_analysis_reads_the_session_folder(session):
    from robopatient.analysis.loading import load_paths
    folder, _, _, _ = session
    sessions = {s.id: s for s in load_paths([folder])}
    assert sorted(sessions) == ["S5_Female", "S5_Female_Pilot", "S5_Male", "S5_Male_Pilot"]
    assert len(sessions["S5_Male"].trials) == 120 and len(sessions["S5_Female_Pilot"].trials) == 6
    assert all(t.trace is not None and t.trace.time_s[0] == 0.0 for t in sessions["S5_Male"].trials)
