"""Synthetic logs with known answers, written in the reference format and as session folders.

Tests reach the helpers and the known answers through the `synth` fixture (this module):
with --import-mode=importlib a test cannot import a sibling module by name."""

from __future__ import annotations

import json
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from robopatient import reference_format as rf
from robopatient.analysis import figures

RATE_HZ = 1000


def ramp(n: int, onset: int, peak: float, slope_per_sample: float = 0.05) -> np.ndarray:
    """Floor (1.00 N) until `onset`, then +0.05 N per sample up to `peak`, then held.
    Values are exact in the 2-decimal trace format, so trigger times are known exactly:
    a target T is first reached at sample onset + (T - 1) / 0.05."""
    k = np.arange(n)
    return np.minimum(1.0 + slope_per_sample * np.clip(k - onset, 0, None), max(peak, 1.0))


def write_voice(root: Path, subject: int, folder: str, rows: list[tuple],
                forces: dict[int, np.ndarray]) -> Path:
    """rows: (trial, target, track, amplitude, pitch, choice '1'/'0'/'n')."""
    d = root / f"S{subject}" / folder
    d.mkdir(parents=True, exist_ok=True)
    rf.write_table(d / rf.table_name(subject, len(rows)), [rf.TableRow(*r[:5], rf.parse_choice(r[5])) for r in rows])
    for trial, f in forces.items():
        rf.write_trace(d / rf.trace_name(trial, subject), np.arange(f.size) / RATE_HZ, f)
    return d


# Known answers of the `study` fixture, used by the tests.
# S1 Male, 10 trials: targets 5 x5 then 10 x5; choices 1 1 0 n 1 | 1 0 0 1 n.
MALE_CHOICES = ["1", "1", "0", "n", "1", "1", "0", "0", "1", "n"]
MALE_TARGETS = [5] * 5 + [10] * 5
MALE_PEAKS = [20, 30, 4, 25, 40, 30, 35, 45, 50, 12]  # trial 3 never reaches its 5 N target
# S1 Female, 10 trials: targets 10 x5 then 5 x5; choices: many missing answers.
FEMALE_CHOICES = ["n", "n", "1", "n", "n", "0", "n", "1", "n", "n"]
FEMALE_TARGETS = [10] * 5 + [5] * 5
FEMALE_PEAKS = [15, 20, 25, 30, 35, 10, 15, 20, 25, 30]
AMPS = [1.0, 1 / 3, 1 / 9, 1 / 27]
PITCHES = [0.7, 0.9, 1.1, 1.3]
ONSET = 200  # samples; so a 5 N target triggers at 0.280 s, a 10 N target at 0.380 s
N_SAMPLES = 3000


def rows_of(targets, choices):
    return [(i + 1, t, 1, AMPS[i % 4], PITCHES[(i // 4) % 4], c)
            for i, (t, c) in enumerate(zip(targets, choices))]


def write_session_folder(folder: Path, participant: str, rows: list[dict],
                         forces: dict[int, np.ndarray]) -> Path:
    """A session folder in robopatient.session's layout (written with its own log writer):
    session.json, trials.csv, samples/<seq>-1.csv at 80 Hz, the whole trace in the palpation
    window. rows: trial, voice, block ('familiarisation' or a number), target_n, track,
    amplitude, pitch, answer; `forces` is keyed by the row's position (1-based)."""
    from robopatient.records.samples import csv_line, samples_csv
    from robopatient.session import logs

    (folder / "samples").mkdir(parents=True, exist_ok=True)
    (folder / "session.json").write_text(json.dumps({"participant": participant}))
    lines = [csv_line(list(logs.TRIAL_COLUMNS))]
    for seq, r in enumerate(rows, start=1):
        f = forces[seq]
        t = 12.5 + np.arange(f.size) / 80.0  # an 80 Hz board; device time does not start at 0
        n = f.size
        samples = samples_csv(np.arange(n), t, t, np.zeros((n, 4)), f, f, np.zeros((n, 4), np.uint8),
                                   ["palpate"] * n)
        name = logs.SessionLog.samples_name(seq, 1)
        (folder / name).write_bytes(samples)
        row = {c: None for c in logs.TRIAL_COLUMNS}
        row.update(seq=seq, attempt=1, valid=True, run=1, voice=r["voice"], trial=r["trial"],
                   phase="familiarisation" if r["block"] == "familiarisation" else "main",
                   block=1 if r["block"] == "familiarisation" else r["block"], target_n=r["target_n"],
                   track=r["track"], amplitude=r["amplitude"], pitch=r["pitch"], answer=r["answer"],
                   samples=name, n_samples=n, checkpoint=logs.SessionLog.checkpoint_name(seq, 1))
        lines.append(csv_line([row[c] for c in logs.TRIAL_COLUMNS]))
    (folder / "trials.csv").write_bytes(b"".join(lines))
    return folder


@pytest.fixture
def synth():
    """This module: ramp, write_voice, write_session_folder and the study's known answers."""
    return sys.modules[__name__]


@pytest.fixture
def study(tmp_path: Path) -> Path:
    """A small reference-format study: S1 Male, S1 Female (mostly missing answers) and
    S1 Male_Pilot."""
    root = tmp_path / "study"
    male = {i + 1: ramp(N_SAMPLES, ONSET, p) for i, p in enumerate(MALE_PEAKS)}
    male[2] = male[2][:2800]  # a short trace
    write_voice(root, 1, "Male", rows_of(MALE_TARGETS, MALE_CHOICES), male)
    female = {i + 1: ramp(N_SAMPLES, ONSET, p) for i, p in enumerate(FEMALE_PEAKS)}
    female[4] = np.full(N_SAMPLES, 1.0)  # never leaves the floor (and so never reaches 10 N)
    # In contact when recording starts, then released and pressed again (10 N at 0.280 s).
    female[5] = np.concatenate([np.full(100, 8.0), ramp(N_SAMPLES - 100, 0, 35)])
    write_voice(root, 1, "Female", rows_of(FEMALE_TARGETS, FEMALE_CHOICES), female)
    write_voice(root, 1, "Male_Pilot", [(1, 5, 1, 1.0, 0.7, "1"), (2, 10, 2, 1 / 3, 0.9, "0")],
                {1: ramp(N_SAMPLES, ONSET, 9), 2: ramp(N_SAMPLES, ONSET, 15)})
    return root


@pytest.fixture
def analysis_config(tmp_path: Path) -> Path:
    """The synthetic sessions have 10 trials, so first/last windows of 4 trials."""
    p = tmp_path / "analysis.toml"
    p.write_text("[analysis]\nwindow_trials = 4\n")
    return p


# --------------------------------------------------------------------------- report checks


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.open = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a["src"])
        if tag == "a":
            self.links.append(a["href"])
        if tag not in ("img", "meta", "br"):
            self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open and self.open[-1] == tag, f"</{tag}> closes <{self.open[-1:]}>"
        self.open.pop()


def _check_report(out: Path) -> _Links:
    """A valid HTML tree (every tag closed in order) whose images and links all exist."""
    parser = _Links()
    parser.feed((out / "report.html").read_text(encoding="utf-8"))
    parser.close()
    assert parser.open == []
    assert len(parser.images) == len(figures.FIGURES)
    for ref in parser.images + parser.links:
        assert (out / ref).is_file(), ref
    for src in parser.images:
        img = imread(out / src)[..., :3]
        assert img.std() > 0.05, f"{src} looks blank"
        # Axes, ticks and labels are grey; data are drawn in colour. An empty set of axes has
        # no coloured pixel at all; require a few hundred (a dozen markers).
        coloured = (img.max(axis=2) - img.min(axis=2) > 0.15).sum()
        assert coloured > 200, f"{src} has axes but no data ({coloured} coloured pixels)"
    return parser


@pytest.fixture
def check_report():
    """check_report(out_dir): valid HTML, every image and link present, no blank figure."""
    return _check_report
