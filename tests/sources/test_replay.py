"""Real study traces replayed through the replay source and the pipeline give back the recorded values."""

import numpy as np
import pytest

from robopatient.config import Config, config_from_dict
from robopatient.signal import make_pipeline
from robopatient.sources import RawBlock, open_source

CASES = [("S5", "Male", 1), ("S7", "Female", 37), ("S8", "Male", 118)]


def _read_by_hand(path):
    # Independent of robopatient.reference_format: plain split of each line.
    lines = path.read_text().splitlines()[1:]
    return np.array([float(line.split()[1]) for line in lines if line.strip()])


def _target_by_hand(table, trial):
    for line in table.read_text().splitlines()[1:]:
        parts = line.split()
        if parts and int(parts[0]) == trial:
            return float(parts[1])
    raise AssertionError("trial not in table")


@pytest.mark.parametrize("subject, voice, trial", CASES)
def test_replay_gives_back_the_recorded_trace(study_data, subject, voice, trial):
    folder = study_data / subject / voice
    trace = folder / f"T{trial} {subject}.txt"
    expected = _read_by_hand(trace)
    target = _target_by_hand(folder / f"{subject} Exp T120.txt", trial)
    config = config_from_dict({"acquisition": {"replay": {"speed": 0}}})  # as fast as possible
    src = open_source(config, "replay", path=str(trace))
    src.start()
    pipe = make_pipeline(config, src)
    blocks = []
    while (raw := src.read()) is not None:
        blocks.append(pipe.process(raw))
    src.close()
    got = np.concatenate([b.filtered_n for b in blocks])
    assert len(got) == len(expected)
    assert got.min() == pytest.approx(expected.min()) == pytest.approx(1.0)
    assert got.max() == pytest.approx(expected.max())
    crossing = np.flatnonzero(expected >= target)
    assert crossing.size, "the chosen trial reaches its target"
    assert np.flatnonzero(got >= target)[0] == crossing[0]
    t = np.concatenate([b.t_device_s for b in blocks])
    assert t[crossing[0]] == pytest.approx(crossing[0] / 1000.0)


def test_replay_in_real_time_paces_itself(study_data):
    trace = study_data / "S5" / "Male" / "T1 S5.txt"
    src = open_source(Config(), "replay", path=str(trace))
    src.speed = 10.0  # 3 s trace in ~0.3 s
    src.start()
    blocks = []
    assert src.finished.wait(5.0)
    while (raw := src.read(0.05)) is not None:
        blocks.append(raw)
    src.close()
    raw = RawBlock.concat(blocks)
    assert len(raw) == 3000
    assert raw.t_host_s[-1] - raw.t_host_s[0] == pytest.approx(0.3, abs=0.15)
