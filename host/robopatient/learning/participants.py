"""Simulated participants: who answers Agree / Disagree / nothing to a sound at a force.

Two kinds behind one interface (`SimulatedParticipant`):
- `FileParticipant`, loaded by `load_participant(path)` from a `robopatient.participant/1` JSON
  file (../shared/data/participants holds models fitted to the study's answers);
- `ParametricParticipant`: a preferred pitch and amplitude that move linearly with force, a slope
  (how fast agreement falls with distance from the preference) and a lapse rate; for tests.

Answers: with probability `p_no_answer` no answer (Answer.NONE); otherwise Agree with
`p_agree(force, amplitude, pitch)` (the probability of Agree given an answer). `answer()` always
draws two uniforms from the caller's generator, so every agent facing the same participant and
seed sees the same pattern of no-answers (common random numbers make comparisons sharper).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from robopatient import files
from robopatient.answers import Answer
from robopatient.errors import InputError, RobopatientError
from robopatient.learning.actions import amplitude_to_db

SCHEMA = "robopatient.participant/1"


class DataFileError(RobopatientError):
    """A data file (participant model, population prior) that cannot be used; the message names
    the file and the field."""

    def __init__(self, path: str | Path, field_name: str, message: str):
        self.path = Path(path)
        self.field = field_name
        super().__init__(f"{path}: field '{field_name}': {message}")


class ParticipantFileError(DataFileError):
    """A participant file that cannot be used."""


@runtime_checkable
class SimulatedParticipant(Protocol):
    id: str
    voice: str
    force_schedule: list[float] | None
    p_no_answer: float

    def p_agree(self, force: float, amplitude: float, pitch: float) -> float: ...

    def answer(self, force: float, amplitude: float, pitch: float,
               rng: np.random.Generator) -> Answer: ...


def _draw_answer(p_agree: float, p_no_answer: float, rng: np.random.Generator) -> Answer:
    u_no, u_agree = rng.random(2)
    if u_no < p_no_answer:
        return Answer.NONE
    return Answer.AGREE if u_agree < p_agree else Answer.DISAGREE


def _level(axis: tuple[float, ...], value: float) -> int | None:
    """Index of `value` on a grid axis (relative tolerance: files round 1/3 to 0.333333)."""
    for i, level in enumerate(axis):
        if math.isclose(value, level, rel_tol=1e-4, abs_tol=1e-9):
            return i
    return None


# --------------------------------------------------------------------------- from a file


@dataclass
class FileParticipant:
    """A participant model from a `robopatient.participant/1` file.

    On the file's grid `p_agree` is the table entry; between grid points it is interpolated
    linearly in force, amplitude in dB and pitch (continuous actions, trigger forces off the
    targets); outside the grid it takes the nearest edge value.
    """

    id: str
    voice: str
    model: str
    forces_n: tuple[float, ...]
    amplitudes: tuple[float, ...]
    pitches: tuple[float, ...]
    table: np.ndarray  # [force][amplitude][pitch] -> P(Agree | answered)
    p_no_answer: float
    force_schedule: list[float] | None
    oracle_p: float | None = None
    random_p: float | None = None
    path: Path | None = None
    _interp: Any = field(init=False, repr=False)  # scipy's RegularGridInterpolator

    def __post_init__(self) -> None:
        # RegularGridInterpolator needs ascending axes; amplitudes are usually given loudest first.
        axes = [np.array(self.forces_n, float), np.array([amplitude_to_db(a) for a in self.amplitudes]),
                np.array(self.pitches, float)]
        orders = [np.argsort(a) for a in axes]
        table = self.table[np.ix_(*orders)]
        # scipy here, not at module level: the kiosk imports this package on its start-up path.
        from scipy.interpolate import RegularGridInterpolator
        self._interp = RegularGridInterpolator([a[o] for a, o in zip(axes, orders)], table)
        self._bounds = [(a.min(), a.max()) for a in axes]

    def p_agree(self, force: float, amplitude: float, pitch: float) -> float:
        i, j, k = _level(self.forces_n, force), _level(self.amplitudes, amplitude), _level(self.pitches, pitch)
        if i is not None and j is not None and k is not None:
            return float(self.table[i, j, k])  # fast path: the bench asks on the grid
        if amplitude <= 0:
            raise ValueError(f"amplitude must be > 0, got {amplitude}")
        point = [min(max(v, lo), hi) for v, (lo, hi) in
                 zip((force, amplitude_to_db(amplitude), pitch), self._bounds)]
        return float(self._interp(point)[0])

    def answer(self, force: float, amplitude: float, pitch: float,
               rng: np.random.Generator) -> Answer:
        return _draw_answer(self.p_agree(force, amplitude, pitch), self.p_no_answer, rng)


def _field(data: dict[str, Any], name: str, path: Path, kind: type | tuple[type, ...]) -> Any:
    if name not in data:
        raise ParticipantFileError(path, name, "missing")
    value = data[name]
    if not isinstance(value, kind) or isinstance(value, bool):
        want = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise ParticipantFileError(path, name, f"expected {want}, got {type(value).__name__}")
    return value


def _axis(data: dict[str, Any], name: str, path: Path, positive: bool = True) -> tuple[float, ...]:
    values = _field(data, name, path, list)
    if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                             for v in values):
        raise ParticipantFileError(path, name, "expected a non-empty list of numbers")
    if positive and any(v <= 0 for v in values):
        raise ParticipantFileError(path, name, f"values must be > 0, got {values}")
    if len(set(values)) != len(values):
        raise ParticipantFileError(path, name, f"values must be distinct, got {values}")
    return tuple(float(v) for v in values)


def _probability(value: Any, path: Path, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise ParticipantFileError(path, name, f"expected a probability in [0, 1], got {value!r}")
    return float(value)


def parse_participant(data: Any, path: str | Path = "<data>") -> FileParticipant:
    """Validate `robopatient.participant/1` data; ParticipantFileError names the bad field."""
    path = Path(path)
    if not isinstance(data, dict):
        raise ParticipantFileError(path, "<top level>", f"expected a JSON object, got {type(data).__name__}")
    schema = _field(data, "schema", path, str)
    if schema != SCHEMA:
        raise ParticipantFileError(path, "schema", f"expected {SCHEMA!r}, got {schema!r}")
    pid = _field(data, "id", path, str)
    voice = _field(data, "voice", path, str)
    model = data.get("model", "")
    if not isinstance(model, str):
        raise ParticipantFileError(path, "model", f"expected str, got {type(model).__name__}")
    forces, amps, pitches = (_axis(data, "forces_n", path), _axis(data, "amplitudes", path),
                             _axis(data, "pitches", path))
    try:
        table = np.array(_field(data, "p_agree", path, list), dtype=float)
    except (ValueError, TypeError):
        raise ParticipantFileError(path, "p_agree", "expected nested lists of numbers "
                                   "[force][amplitude][pitch]") from None
    shape = (len(forces), len(amps), len(pitches))
    if table.shape != shape:
        raise ParticipantFileError(path, "p_agree", f"expected shape {list(shape)} "
                                   f"(forces x amplitudes x pitches), got {list(table.shape)}")
    if not np.all((table >= 0) & (table <= 1)):
        raise ParticipantFileError(path, "p_agree", "every entry must be a probability in [0, 1]")
    p_no = _probability(_field(data, "p_no_answer", path, (int, float)), path, "p_no_answer")
    if p_no >= 1.0:
        raise ParticipantFileError(path, "p_no_answer", "must be < 1 (the participant never answers)")
    schedule = data.get("force_schedule")
    if schedule is not None:
        if not isinstance(schedule, list) or not schedule:
            raise ParticipantFileError(path, "force_schedule", "expected a non-empty list of target forces")
        for t, f in enumerate(schedule):
            if isinstance(f, bool) or not isinstance(f, (int, float)) or _level(forces, f) is None:
                raise ParticipantFileError(path, "force_schedule", f"trial {t + 1}: {f!r} is not one of "
                                           f"forces_n {list(forces)}")
        schedule = [float(f) for f in schedule]
    summaries = {k: _probability(data[k], path, k) if data.get(k) is not None else None
                 for k in ("oracle_p", "random_p")}
    return FileParticipant(pid, voice, model, forces, amps, pitches, table, p_no, schedule,
                           summaries["oracle_p"], summaries["random_p"], path)


def load_participant(path: str | Path) -> FileParticipant:
    """Read and validate one participant file."""
    path = Path(path)
    try:
        data = files.read_json(path, "participant")
    except InputError as exc:
        raise ParticipantFileError(path, "<file>", exc.detail()) from exc
    return parse_participant(data, path)


def participant_files(paths: Sequence[str | Path]) -> list[Path]:
    """Files named directly, plus every *.json inside named folders, in a stable order."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found.extend(sorted(p.glob("*.json")))
        else:
            found.append(p)
    return found


# --------------------------------------------------------------------------- parametric


@dataclass
class ParametricParticipant:
    """A synthetic participant whose preferred sound moves linearly with force.

    P(Agree) = lapse / 2 + (1 - lapse) * exp(-slope * d^2), where d is the distance from the
    preferred (pitch, amplitude dB) in units of `pitch_span` and `db_span`: the preference is
    agreed with at 1 - lapse/2, far-away sounds at lapse/2.
    """

    id: str = "parametric"
    voice: str = "male"
    pitch_at: tuple[float, float] = (1.0, 1.0)  # preferred pitch at force_range[0], [1]
    amplitude_db_at: tuple[float, float] = (-14.3, -14.3)  # preferred amplitude (dB) there
    force_range: tuple[float, float] = (5.0, 20.0)
    slope: float = 4.0
    lapse: float = 0.05
    p_no_answer: float = 0.0
    force_schedule: list[float] | None = None
    pitch_span: float = 0.6
    db_span: float = 28.63

    def __post_init__(self) -> None:
        if not 0.0 <= self.lapse <= 1.0:
            raise ValueError(f"lapse must be in [0, 1], got {self.lapse}")
        if not 0.0 <= self.p_no_answer < 1.0:
            raise ValueError(f"p_no_answer must be in [0, 1), got {self.p_no_answer}")
        if self.slope < 0 or self.force_range[0] >= self.force_range[1]:
            raise ValueError("slope must be >= 0 and force_range increasing")

    def preferred(self, force: float) -> tuple[float, float]:
        """(pitch, amplitude dB) preferred at `force` (clamped to force_range)."""
        lo, hi = self.force_range
        w = min(max((force - lo) / (hi - lo), 0.0), 1.0)
        return (self.pitch_at[0] + w * (self.pitch_at[1] - self.pitch_at[0]),
                self.amplitude_db_at[0] + w * (self.amplitude_db_at[1] - self.amplitude_db_at[0]))

    def p_agree(self, force: float, amplitude: float, pitch: float) -> float:
        if amplitude <= 0:
            raise ValueError(f"amplitude must be > 0, got {amplitude}")
        pref_pitch, pref_db = self.preferred(force)
        d2 = ((pitch - pref_pitch) / self.pitch_span) ** 2 + \
             ((amplitude_to_db(amplitude) - pref_db) / self.db_span) ** 2
        return self.lapse / 2 + (1 - self.lapse) * math.exp(-self.slope * d2)

    def answer(self, force: float, amplitude: float, pitch: float,
               rng: np.random.Generator) -> Answer:
        return _draw_answer(self.p_agree(force, amplitude, pitch), self.p_no_answer, rng)


def study_schedule(targets: list[float], rng: np.random.Generator, block: int = 10,
                   blocks_per_target: int = 3) -> list[float]:
    """A study-like trial schedule: blocks of `block` trials, each target `blocks_per_target`
    times in random order (the study shuffled its 12 (track, target) pairs per voice)."""
    blocks = np.repeat(np.asarray(targets, float), blocks_per_target)
    return [float(f) for f in np.repeat(rng.permutation(blocks), block)]
