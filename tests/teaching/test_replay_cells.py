"""Replay of per-cell traces: the centre of pressure matches the trace's own position columns
when the plate geometry is configured to match; exam and session samples replay too."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from robopatient.config import Config, PlateConfig
from robopatient.signal import make_pipeline
from robopatient.sources.cell_traces import CellTrace, CellTraceError, read_cell_trace, write_cell_trace
from robopatient.sources.emulator.profiles import cell_weights
from robopatient.sources.replay import ReplaySource

from .conftest import teach_json

CELLS = [[-100.0, -90.0], [100.0, -90.0], [100.0, 90.0], [-100.0, 90.0]]  # not the default plate
POSITIONS = [(-60.0, 50.0), (0.0, 0.0), (70.0, -40.0), (-20.0, -70.0), (55.0, 60.0)]


def make_trace(rate_hz: float = 1000.0, rng=np.random.default_rng(3)) -> CellTrace:
    """Presses of 25 N at known positions, 1 s each with 0.5 s rests, spread over CELLS."""
    t = np.arange(0.0, len(POSITIONS) * 1.5, 1.0 / rate_hz)
    cells = np.zeros((len(t), 4))
    pos = np.full((len(t), 2), np.nan)
    for k, xy in enumerate(POSITIONS):
        on = (t >= k * 1.5 + 0.25) & (t < k * 1.5 + 1.25)
        ramp = np.clip(np.minimum(t - (k * 1.5 + 0.25), k * 1.5 + 1.25 - t) / 0.15, 0, 1)
        cells[on] = np.outer(25.0 * ramp[on], cell_weights(xy, CELLS))
        pos[on] = xy
    cells += rng.normal(0.0, 0.05, cells.shape)
    return CellTrace(t, cells, cells.sum(axis=1), pos)


def replay_cop(path: Path, cells) -> tuple[np.ndarray, np.ndarray]:
    config = dataclasses.replace(Config(), plate=PlateConfig(cell_positions_mm=cells))
    src = ReplaySource(path, speed=0)
    assert src.per_cell and not src.processed
    pipe = make_pipeline(config, src)
    src.start()
    blocks = []
    while (raw := src.read()) is not None:
        blocks.append(pipe.process(raw))
    src.close()
    return np.concatenate([b.cop_mm for b in blocks]), np.concatenate([b.filtered_n for b in blocks])


def test_cop_matches_the_traces_position_columns_with_matching_geometry(tmp_path: Path):
    path = tmp_path / "earlier_study.txt"
    write_cell_trace(path, make_trace())
    assert path.read_text().splitlines()[0] == "Time LC_1 LC_2 LC_3 LC_4 Palpation Force X_pos Y_pos"
    trace = read_cell_trace(path)
    cop, force = replay_cop(path, CELLS)
    # Above a few N (DESIGN.md: the centre of pressure wanders below), including the ramps where
    # the lightest-loaded cell carries less than the 0.5 N dead-band.
    firm = (force > 5.0) & np.isfinite(trace.position_mm).all(axis=1)
    assert firm.sum() > 3000
    err = np.linalg.norm(cop[firm] - trace.position_mm[firm], axis=1)
    assert np.median(err) < 0.5 and err.max() < 3.0
    # with the default (mismatched) plate geometry the same trace lands elsewhere
    wrong, _ = replay_cop(path, PlateConfig().cell_positions_mm)
    assert np.median(np.linalg.norm(wrong[firm] - trace.position_mm[firm], axis=1)) > 5.0


@pytest.mark.slow
def test_exam_samples_replay_to_their_recorded_centre_of_pressure(tmp_path: Path):
    folder, d = teach_json("--case", "appendicitis", "--trainee", "careless", "--fast", "--out", str(tmp_path))
    trace = read_cell_trace(folder / "samples.csv")
    assert trace.position_mm is not None and len(trace.time_s) > 500
    cop, force = replay_cop(folder, PlateConfig().cell_positions_mm)  # the exam folder itself
    firm = force > 10.0
    assert np.nanmax(np.abs(cop[firm] - trace.position_mm[firm])) < 0.05
    # and an exam over the replayed trace finds the same regions, ends at its end, unanswered
    _, again = teach_json("--case", "appendicitis", "--source", "replay", "--path", str(folder), "--fast",
                          "--out", str(tmp_path / "replayed"))
    assert {k: again["answer"][k] for k in ("named", "answered", "correct")} == {
        "named": None, "answered": False, "correct": False}
    assert again["verdict"] == "fail"
    assert again["coverage"]["deep"] == d["coverage"]["deep"]
    assert again["max_force_n"] == pytest.approx(d["max_force_n"], abs=0.01)


@pytest.mark.parametrize("text,words", [
    ("Time LC_1 LC_2 LC_3\n0 1 2 3\n", "four cell"),
    ("Time LC_1 LC_2 LC_3 LC_4\n", "no samples"),
    ("Time LC_1 LC_2 LC_3 LC_4\n0 1 2 3 x\n", "do not parse"),
    ("Time LC_1 LC_2 LC_3 LC_4\n0 1 2 3 4\n1 1 2 3 nan\n", "line 3: time and cell values must be finite"),
    ("Time LC_1 LC_2 LC_3 LC_4\n1 1 2 3 4\n0 1 2 3 4\n", "line 3: time goes backwards"),
])
def test_bad_cell_traces_are_named(tmp_path: Path, text, words):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(CellTraceError, match=words):
        read_cell_trace(path)
