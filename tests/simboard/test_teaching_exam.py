"""A teaching exam on the simulated board running the real firmware: presses at positions
become per-cell forces of the four simulated HX711s; the exam finds the regions and the pain."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robopatient.audio.player import open_player
from robopatient.config import Config
from robopatient.protocol import GetInfo, SetScale
from robopatient.sources.emulator.profiles import force_script
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import shipped_cases
from robopatient.teaching.create import new_exam
from robopatient.teaching.machine import ExamState
from robopatient.teaching.scripted_trainee import systematic

pytestmark = pytest.mark.simboard

COUNTS_PER_N = (2180.0, 2240.0, 2205.0, 2195.0)  # the simulated cells' (hardware/sim defaults)


def test_systematic_exam_on_the_simulated_board(sim_board, host, tmp_path):
    config = Config()
    case = shipped_cases()["appendicitis"]
    amap = AbdomenMap.from_config(config.teaching.abdomen)
    trainee = systematic(case, amap)
    script = tmp_path / "trainee.txt"
    script.write_text(force_script(trainee.profile(config.plate.cell_positions_mm), trainee.end_s + 0.5))

    board = sim_board("--noise-n", "0.05")
    src = host.connect(board.port)
    for cell, scale in enumerate(COUNTS_PER_N):  # the factory calibration of these cells
        src.command(SetScale, channel=cell, counts_per_n=scale)
    src.command(GetInfo)  # the host converts with the board's scales as INFO reports them
    player = open_player(dataclasses.replace(config.audio, backend="none"))
    engine = new_exam(config, src, case, player=player, data_dir=tmp_path / "exams", trainee_id="sim")
    try:
        engine.start()
        deadline_wall = 120.0
        while engine.snapshot().taring:  # the host's 2 s no-load tare on the board's data
            assert not engine.wait(0.05)
            deadline_wall -= 0.05
            assert deadline_wall > 0, "the tare never ended"
        board.control(f"play {script}")
        engine.begin()
        if trainee.ask_first:
            engine.ask()
        actions = list(trainee.actions)  # (script time, "inspire" | "cough"), as the trainee does them
        while engine.t_s < trainee.end_s + 0.3:  # board time: the board may run faster than real time
            while actions and actions[0][0] <= engine.t_s:
                getattr(engine, actions.pop(0)[1])()
            assert not engine.wait(0.05)
            deadline_wall -= 0.05
            assert deadline_wall > 0, f"the exam did not reach its end: t_s={engine.t_s}"
        engine.done()
        engine.answer(trainee.answer)
        assert engine.wait(10.0)
    finally:
        engine.close()
        player.close()
    assert engine.state == ExamState.DEBRIEF
    d = engine.debrief.to_dict()
    assert sorted(d["coverage"]["light"]) == sorted(REGIONS)
    # light palpation hurt at the right iliac fossa: the trainee eases off there instead of pressing deeply
    assert d["coverage"]["light_hurt"] == ["right_iliac"]
    assert sorted(d["coverage"]["deep"]) == sorted(r for r in REGIONS if r != "right_iliac")
    assert d["tender_examined_last"] is True and d["answer"]["correct"] is True
    assert not any(e["kind"] == "rebound" for e in d["pain_events"])  # no rapid release: current teaching
    tenderness = [e for e in d["pain_events"] if e["cause"] == "tenderness"]
    assert tenderness and all(amap.region_at(e["x_mm"], e["y_mm"]) == "right_iliac" for e in tenderness)
    assert d["verdict"] == "pass", [c["id"] for c in d["checklist"] if not c["passed"]]
    assert abs(d["max_force_n"] - 28.0) < 1.5
    # the path runs through every region centre within a few mm
    path = np.asarray(d["path"])[:, 1:]
    for r in REGIONS:
        centre = np.asarray(amap.region_centre_mm(r))
        assert np.linalg.norm(path - centre, axis=1).min() < 5.0, r
