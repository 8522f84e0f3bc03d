"""Force bands from the phantom in use: an experienced examiner's recorded exams become the
light and deep bands, the dwell, the safe limit and the case force scale.

Textbooks give light and deep palpation as depth (about 1 cm and 4-5 cm), not force, and the
force for a depth depends on the phantom. The procedure (README, "Calibrating a phantom"): an
experienced examiner records, on this phantom, (1) a light pass over the regions, (2) a deep pass
over them, (3) last, one press as hard as they would ever press. Those exams (`--from`, in order)
are cut into presses (the force above `touch_min_n`; taps shorter than `tap_max_s` are left out),
and:

- the last press is the limit: `safe_limit_n` = its peak;
- the others split, in time order, into a light pass then a deep pass where the split makes the
  two groups' log peaks tightest (light always before deep, as recorded);
- the light band ends and the deep band begins at the geometric mean of the light pass's 90th
  percentile peak and the deep pass's 10th (no gap between the bands: every press is one or the
  other);
- `dwell_s` = half the examiner's median hold (time at 80 % or more of the press's own peak): a
  judgement call, their shortest deliberate press is about half their usual one;
- `force_scale` = the geometric mean of the passes' median peaks against REFERENCE_LIGHT_N and
  REFERENCE_DEEP_N, the passes the shipped cases were written for (the systematic trainee's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np

from robopatient.config import CALIBRATED_KEYS, TeachingConfig
from robopatient.errors import RobopatientError
from robopatient.records.errors import RecordError
from robopatient.teaching.exam_log import read_exam_samples

# The examiner the shipped cases were written for (judgement call: the forces the cases' onsets and
# gains were tuned against, the systematic trainee's light and deep presses).
REFERENCE_LIGHT_N = 9.0
REFERENCE_DEEP_N = 28.0
MIN_PASS_PRESSES = 3
HOLD_FRACTION = 0.8


class CalibrationError(RobopatientError):
    """Exams that cannot give bands, or a calibration file that cannot be used; says why."""


@dataclass(frozen=True)
class Press:
    start_s: float
    peak_n: float
    hold_s: float


@dataclass(frozen=True)
class Calibration:
    light_max_n: float
    deep_min_n: float
    safe_limit_n: float
    dwell_s: float
    force_scale: float
    light_peaks: tuple[float, ...]
    deep_peaks: tuple[float, ...]
    exams: tuple[str, ...]

    def values(self) -> dict[str, float]:
        return {k: round(getattr(self, k), 3) for k in CALIBRATED_KEYS}


def presses(t: np.ndarray, force: np.ndarray, touch_min_n: float, tap_max_s: float) -> list[Press]:
    """The presses of a force trace: each run of frames at or above touch_min_n that lasts
    longer than a tap."""
    above = np.r_[False, np.asarray(force) >= touch_min_n, False]
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        if t[b - 1] - t[a] <= tap_max_s:
            continue
        seg_t, seg_f = t[a:b], force[a:b]
        peak = float(seg_f.max())
        held = seg_t[seg_f >= HOLD_FRACTION * peak]
        out.append(Press(float(seg_t[0]), peak, float(held[-1] - held[0]) if len(held) else 0.0))
    return out


def split_passes(peaks: list[float]) -> int:
    """Index k: peaks[:k] the light pass, peaks[k:] the deep pass (tightest log-peak groups)."""
    logs = np.log(np.asarray(peaks))
    best, best_k = math.inf, 0
    for k in range(MIN_PASS_PRESSES, len(logs) - MIN_PASS_PRESSES + 1):
        cost = logs[:k].var() * k + logs[k:].var() * (len(logs) - k)
        if logs[:k].mean() < logs[k:].mean() and cost < best:
            best, best_k = cost, k
    return best_k


def calibrate(exam_dirs: list[str | Path], config: TeachingConfig | None = None) -> Calibration:
    c = config or TeachingConfig()
    found: list[Press] = []
    offset = 0.0
    for folder in exam_dirs:
        try:
            s = read_exam_samples(folder)
        except RecordError as exc:
            raise CalibrationError(f"{folder}: cannot read the exam's samples: {exc}") from exc
        keep = np.asarray(s["phase"]) == "examining"
        t, f = s["t_device_s"][keep], s["filtered_n"][keep]
        if not len(t):
            raise CalibrationError(f"{folder}: no examining samples")
        found += [Press(p.start_s + offset, p.peak_n, p.hold_s) for p in presses(t - t[0], f, c.touch_min_n,
                                                                               c.tap_max_s)]
        offset += float(t[-1] - t[0]) + 1.0
    need = 2 * MIN_PASS_PRESSES + 1
    if len(found) < need:
        raise CalibrationError(f"found {len(found)} presses in {len(exam_dirs)} exam(s); the procedure needs at "
                               f"least {need}: a light pass, a deep pass (at least {MIN_PASS_PRESSES} presses "
                               "each), then one limit press")
    limit, passes = found[-1], found[:-1]
    peaks = [p.peak_n for p in passes]
    k = split_passes(peaks)
    if k == 0:
        raise CalibrationError("the presses do not fall into a light pass followed by a deeper pass; record the "
                               "light pass first, then the deep pass, then the limit press")
    light, deep = np.asarray(peaks[:k]), np.asarray(peaks[k:])
    if np.median(deep) < 1.5 * np.median(light):
        raise CalibrationError(f"the deep pass (median {np.median(deep):.1f} N) is not clearly deeper than the light "
                               f"pass (median {np.median(light):.1f} N); record them again")
    if limit.peak_n < deep.max():
        raise CalibrationError(f"the last press ({limit.peak_n:.1f} N) is below the deep pass's hardest "
                               f"({deep.max():.1f} N); the last press must be the limit the examiner would "
                               "never exceed")
    boundary = math.sqrt(float(np.percentile(light, 90)) * float(np.percentile(deep, 10)))
    dwell = 0.5 * float(np.median([p.hold_s for p in passes]))
    scale = math.sqrt(float(np.median(light)) / REFERENCE_LIGHT_N * float(np.median(deep)) / REFERENCE_DEEP_N)
    return Calibration(boundary, boundary, limit.peak_n, max(dwell, 0.05), scale, tuple(light.round(2)),
                       tuple(deep.round(2)), tuple(str(d) for d in exam_dirs))


def calibration_toml(cal: Calibration) -> str:
    lines = [f"# Force bands calibrated on this phantom by `robopatient teach calibrate` "
             f"({datetime.now().isoformat(timespec='seconds')}).",
             f"# From: {', '.join(cal.exams)}",
             f"# Light pass peaks (N): {', '.join(f'{p:g}' for p in cal.light_peaks)}",
             f"# Deep pass peaks (N): {', '.join(f'{p:g}' for p in cal.deep_peaks)}",
             "# Load it with [teaching] calibration = \"THIS FILE\" (or use it as a config file).",
             "[teaching]"]
    lines += [f"{k} = {v!r}" for k, v in cal.values().items()]
    return "\n".join(lines) + "\n"
