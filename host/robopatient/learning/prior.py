"""A population prior: how earlier participants answered, as a start for a new participant.

File format `robopatient.prior/1` (JSON, plain numbers and strings; nothing in it is code)::

    {"schema": "robopatient.prior/1",
     "forces_n": [5, 10, 15, 20], "amplitudes": [1, 0.333333, 0.111111, 0.037037],
     "pitches": [0.7, 0.9, 1.1, 1.3],
     "members": [                       one per person and voice
       {"person": "S5", "voice": "male",
        "sources": ["S5_Male.additive.json", "S5_Male.interaction.json"],
        "n_answers": 120 | null,         answers it was fitted from (null: a model file)
        "p_agree": [[[...]]]}],          [force][amplitude][pitch] P(Agree | answered)
     "p_agree": [[[...]]]}               the population: mean over members, each person weighing
                                         the same (each of a person's voices half)

The top-level `p_agree` is written for readers; on loading it is recomputed from `members`, which
also let `without(person)` leave a person out (the benchmark's leave-one-participant-out holds out
the person being scored). The file's sha256 names it in a session's metadata.
A member comes from participant model files (their table; a person's model variants averaged)
or from study sessions (an additive logistic model fitted to the answers; `fit_additive`).

How agents use it (make_agent, `<name>+prior` in the benchmark; why: learning/README.md):
PPO sets its critic's output bias to the population's mean reward; a factored policy learns its
logits along the principal directions of the members' preferences (`effect_bases`: the loud-quiet
split the study's persons share, whichever way each of them leans, learns `prior_shape_gain` x
faster) at `prior_lr`; the policy's output biases lean by `prior_logit_scale` x the centred
`safe_scores` (each sound's worst value over the members) per amplitude and per pitch (factored)
or per sound (joint); Thompson adds `thompson_prior_strength` pseudo-answers split as the
population's P(Agree) per sound. The two leaning strengths default to 0, the measured best: the
prior gives the start no direction.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from robopatient import files
from robopatient.answers import Answer
from robopatient.errors import InputError, RobopatientError
from robopatient.learning.participants import (
    DataFileError,
    FileParticipant,
    ParticipantFileError,
    _level,
    load_participant,
    participant_files,
)

SCHEMA = "robopatient.prior/1"


class PriorFileError(DataFileError):
    """A prior file that cannot be used."""


def person_of(participant_id: str, voice: str) -> str:
    """The person behind a participant id: 'S5_Male' with voice 'male' -> 'S5'."""
    return re.sub(rf"[_ -]{re.escape(voice)}$", "", participant_id, flags=re.IGNORECASE) or participant_id


@dataclass(frozen=True)
class Member:
    person: str
    voice: str
    sources: tuple[str, ...]
    n_answers: int | None
    p_agree: np.ndarray  # [force][amplitude][pitch]

    def to_dict(self) -> dict[str, Any]:
        return {"person": self.person, "voice": self.voice, "sources": list(self.sources),
                "n_answers": self.n_answers, "p_agree": np.round(self.p_agree, 6).tolist()}


@dataclass(frozen=True)
class Prior:
    forces_n: tuple[float, ...]
    amplitudes: tuple[float, ...]
    pitches: tuple[float, ...]
    members: tuple[Member, ...]
    p_agree: np.ndarray = field(init=False)  # the population table
    path: str = ""  # where it was loaded from ("" if built in memory)
    sha256: str = ""  # of the file's bytes

    def __post_init__(self) -> None:
        if not self.members:
            raise RobopatientError("a prior needs at least one member")
        persons: dict[str, list[np.ndarray]] = {}
        for m in self.members:
            persons.setdefault(m.person, []).append(m.p_agree)
        table = np.mean([np.mean(tables, axis=0) for tables in persons.values()], axis=0)
        object.__setattr__(self, "p_agree", table)

    @property
    def persons(self) -> list[str]:
        return sorted({m.person for m in self.members})

    def without(self, person: str) -> "Prior | None":
        """The same prior with every member of `person` left out (None if nobody is left)."""
        kept = tuple(m for m in self.members if m.person != person)
        return Prior(self.forces_n, self.amplitudes, self.pitches, kept) if kept else None

    def label(self) -> str:
        """One line for the operator: where the prior came from."""
        where = Path(self.path).name if self.path else "built in memory"
        digest = f", sha256 {self.sha256[:12]}" if self.sha256 else ""
        return f"population prior {where} ({len(self.persons)} persons{digest})"

    def source(self) -> dict[str, Any]:
        """Which prior this is, for a session's metadata and the operator: path, content hash."""
        return {"path": self.path, "sha256": self.sha256, "persons": self.persons, "label": self.label()}

    def to_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "forces_n": list(self.forces_n), "amplitudes": list(self.amplitudes),
                "pitches": list(self.pitches), "members": [m.to_dict() for m in self.members],
                "p_agree": np.round(self.p_agree, 6).tolist()}

    def _grid_index(self, amplitudes: list[float], pitches: list[float]) -> tuple[list[int], list[int]]:
        ia = [_level(self.amplitudes, a) for a in amplitudes]
        ip = [_level(self.pitches, p) for p in pitches]
        if None in ia or None in ip:
            raise RobopatientError(f"the prior covers amplitudes {list(self.amplitudes)} and pitches "
                             f"{list(self.pitches)}; the agent's grid is {amplitudes} x {pitches}")
        return ia, ip  # type: ignore[return-value]

    def grid_table(self, forces: list[float] | None, amplitudes: list[float],
                   pitches: list[float]) -> np.ndarray:
        """The population table on an agent's grid: [amplitude][pitch] pooled over forces (or
        [force][amplitude][pitch] for `forces`). Refuses a grid the prior does not cover."""
        ia, ip = self._grid_index(amplitudes, pitches)
        table = self.p_agree[:, ia][:, :, ip]
        if forces is None:
            return table.mean(axis=0)
        found = [_level(self.forces_n, f) for f in forces]
        fi = [i for i in found if i is not None]
        if len(fi) != len(found):
            raise RobopatientError(f"the prior covers forces {list(self.forces_n)}, asked for {forces}")
        return table[fi]


    def safe_scores(self, amplitudes: list[float], pitches: list[float]) -> np.ndarray:
        """[amplitude][pitch]: each sound's worst normalised value over the members, pooled over
        forces. A member's value of a sound is (P - its mean P) / (its best P - its mean P): 1 =
        that person's best, 0 = random. Earlier participants disagree about the direction (some
        like loud, some quiet): the mean preference then points a new person the wrong way half
        the time, while the worst case over members favours the sounds nobody disliked."""
        ia, ip = self._grid_index(amplitudes, pitches)
        scores = []
        for m in self.members:
            t = m.p_agree[:, ia][:, :, ip].mean(axis=0)
            span = t.max() - t.mean()
            scores.append((t - t.mean()) / span if span > 0 else np.zeros_like(t))
        return np.min(scores, axis=0)

    def effect_bases(self, amplitudes: list[float], pitches: list[float], gain: float) -> list[np.ndarray]:
        """Per policy head (amplitude, pitch): a basis for its logits, columns = the principal
        directions of the members' preferences scaled by max(gain x sqrt(share), 1).

        A member's preference over a head's levels is the centred logit of its P(Agree) per level
        (pooled over forces and the other head). The second moment over members (each person
        weighing the same) says which shapes preferences take - not which way they point: the
        study's persons split on whether loud or quiet is best, but all of them vary along one
        loud-to-quiet trend. Learning that direction faster pools each answer's evidence over
        all levels; no direction is slower than without a prior, so a participant unlike the
        population is still learned."""
        ia, ip = self._grid_index(amplitudes, pitches)
        persons: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        for m in self.members:
            t = m.p_agree[:, ia][:, :, ip].mean(axis=0)
            persons.setdefault(m.person, []).append((_centred_logit(t.mean(1)), _centred_logit(t.mean(0))))
        bases = []
        for head in (0, 1):
            moments = [np.mean([np.outer(e[head], e[head]) for e in effects], axis=0)
                       for effects in persons.values()]
            eigvals, eigvecs = np.linalg.eigh(np.mean(moments, axis=0))
            share = np.sqrt(np.maximum(eigvals, 0.0) / max(eigvals.max(), 1e-12))
            bases.append(eigvecs * np.maximum(gain * share, 1.0))
        return bases


def _centred_logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-3, 1 - 1e-3)
    z = np.log(p / (1 - p))
    return z - z.mean()


# --------------------------------------------------------------------------- building


def member_from_participant(model: FileParticipant) -> Member:
    """One member from a participant model file (build_prior averages a person's variants)."""
    return Member(person_of(model.id, model.voice), model.voice.lower(),
                  (model.path.name if model.path else model.id,), None, np.asarray(model.table, float))


def fit_additive(forces: np.ndarray, amps: np.ndarray, pitches: np.ndarray, agree: np.ndarray,
                 grid: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]],
                 ridge: float = 1.0) -> np.ndarray:
    """P(Agree) on the grid from answered trials: logistic, one effect per level of force,
    amplitude and pitch (the participant files' additive model), ridge-penalised so that ~110
    answers over 64 cells give a smooth table. Hand-written (13 parameters, scipy's L-BFGS):
    no library here fits a penalised logistic model, and adding one for this is not worth it."""
    from scipy.optimize import minimize  # only when fitting (an import the session start need not pay)

    idx = []
    for values, axis in zip((forces, amps, pitches), grid):
        levels = [_level(axis, float(v)) for v in values]
        if None in levels:
            raise RobopatientError(f"answer at a level {values[levels.index(None)]} outside the grid {list(axis)}")
        idx.append(np.asarray(levels))
    sizes = [len(a) for a in grid]
    offsets = np.cumsum([1, *sizes[:-1]])
    y = np.asarray(agree, float)

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        z = w[0] + sum(w[o + i] for o, i in zip(offsets, idx))
        p = 1.0 / (1.0 + np.exp(-z))
        nll = -np.sum(y * np.log(p + 1e-12) + (1 - y) * np.log(1 - p + 1e-12))
        g_z = p - y
        grad = np.zeros_like(w)
        grad[0] = g_z.sum()
        for o, i, n in zip(offsets, idx, sizes):
            grad[o:o + n] = np.bincount(i, g_z, minlength=n)
        grad[1:] += 2 * ridge * w[1:]
        return float(nll + ridge * np.sum(w[1:] ** 2)), grad

    w = minimize(loss, np.zeros(1 + sum(sizes)), jac=True, method="L-BFGS-B").x
    z = (w[0] + w[offsets[0]:offsets[0] + sizes[0]][:, None, None]
         + w[offsets[1]:offsets[1] + sizes[1]][None, :, None] + w[offsets[2]:offsets[2] + sizes[2]][None, None, :])
    return 1.0 / (1.0 + np.exp(-z))


def member_from_answers(person: str, voice: str, sources: list[str],
                        rows: Sequence[tuple[float, float, float, Answer]],
                        grid: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]) -> Member:
    """One member from a session's answered trials: (target N, amplitude, pitch, 'agree'|'disagree')."""
    answered = [r for r in rows if r[3] in (Answer.AGREE, Answer.DISAGREE)]
    if len(answered) < 10:
        raise RobopatientError(f"{', '.join(sources)}: only {len(answered)} answered trials (need >= 10)")
    f, a, p, ans = zip(*answered)
    table = fit_additive(np.array(f), np.array(a), np.array(p), np.array([x == Answer.AGREE for x in ans]), grid)
    return Member(person, voice.lower(), tuple(sources), len(answered), table)


def build_prior(members: list[Member], grid: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]) -> Prior:
    """Members of one grid -> a prior; a person's repeated (person, voice) members are averaged."""
    by_key: dict[tuple[str, str], list[Member]] = {}
    for m in members:
        if m.p_agree.shape != tuple(len(a) for a in grid):
            raise RobopatientError(f"{', '.join(m.sources)}: table shape {m.p_agree.shape} differs from the grid")
        by_key.setdefault((m.person, m.voice), []).append(m)
    merged = []
    for (person, voice), ms in by_key.items():
        counts = [m.n_answers for m in ms]
        merged.append(Member(person, voice, tuple(s for m in ms for s in m.sources),
                             None if None in counts else sum(c for c in counts if c is not None),
                             np.mean([m.p_agree for m in ms], axis=0)))
    return Prior(*grid, tuple(merged))


# --------------------------------------------------------------------------- file


def save_prior(prior: Prior, path: str | Path) -> str:
    """Write the prior as JSON; returns the sha256 of the bytes written."""
    data = (files.to_json(prior.to_dict(), indent=1, strict=True) + "\n").encode()
    files.save(path, data)  # atomic: on a full disk the earlier prior there stays whole
    return hashlib.sha256(data).hexdigest()


def _numbers(value: Any, path: Path, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise PriorFileError(path, name, "expected numbers") from None
    if shape is not None and arr.shape != shape:
        raise PriorFileError(path, name, f"expected shape {list(shape)}, got {list(arr.shape)}")
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise PriorFileError(path, name, "expected a non-empty array of finite numbers")
    return arr


def parse_prior(data: Any, path: str | Path = "<data>", sha256: str = "") -> Prior:
    path = Path(path)
    if not isinstance(data, dict):
        raise PriorFileError(path, "<top level>", f"expected a JSON object, got {type(data).__name__}")
    if data.get("schema") != SCHEMA:
        raise PriorFileError(path, "schema", f"expected {SCHEMA!r}, got {data.get('schema')!r}")
    axes = []
    for name in ("forces_n", "amplitudes", "pitches"):
        axis = _numbers(data.get(name), path, name)
        if axis.ndim != 1 or np.any(axis <= 0) or len(set(axis.tolist())) != len(axis):
            raise PriorFileError(path, name, "expected a list of distinct numbers > 0")
        axes.append(tuple(float(v) for v in axis))
    shape = tuple(len(a) for a in axes)
    members = data.get("members")
    if not isinstance(members, list) or not members:
        raise PriorFileError(path, "members", "expected a non-empty list")
    out = []
    for i, m in enumerate(members):
        where = f"members[{i}]"
        if not isinstance(m, dict) or not isinstance(m.get("person"), str) or not isinstance(m.get("voice"), str):
            raise PriorFileError(path, where, "expected an object with 'person' and 'voice' strings")
        table = _numbers(m.get("p_agree"), path, f"{where}.p_agree", shape)
        if np.any((table < 0) | (table > 1)):
            raise PriorFileError(path, f"{where}.p_agree", "every entry must be a probability in [0, 1]")
        n = m.get("n_answers")
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 0):
            raise PriorFileError(path, f"{where}.n_answers", f"expected a count or null, got {n!r}")
        sources = m.get("sources", [])
        if not isinstance(sources, list) or not all(isinstance(s, str) for s in sources):
            raise PriorFileError(path, f"{where}.sources", "expected a list of strings")
        out.append(Member(m["person"], m["voice"], tuple(sources), n, table))
    forces_n, amplitudes, pitches = axes
    return Prior(forces_n, amplitudes, pitches, tuple(out), path=str(path), sha256=sha256)


def load_prior(path: str | Path) -> Prior:
    """Read and validate a prior file (JSON only: nothing in it is executed)."""
    path = Path(path)
    try:
        raw = files.read_bytes(path, "prior")
        data = files.loads_json(files.decode(raw, path), path)
    except InputError as exc:
        raise PriorFileError(path, "<file>", exc.detail()) from exc
    return parse_prior(data, path, hashlib.sha256(raw).hexdigest())


def prior_from_paths(paths: list[str]) -> Prior:
    """A prior file, or a prior built from participant files and folders."""
    files = participant_files(paths)
    if len(files) == 1 and _is_prior_file(files[0]):
        return load_prior(files[0])
    models = [load_participant(f) for f in files]
    if not models:
        raise ParticipantFileError(paths[0], "<file>", "no participant or prior files found")
    grid = (models[0].forces_n, models[0].amplitudes, models[0].pitches)
    try:
        return build_prior([member_from_participant(m) for m in models], grid)
    except ValueError as exc:
        raise PriorFileError(paths[0], "<file>", str(exc)) from exc


def held_out_priors(prior: Prior | None, participants: list[FileParticipant]) -> list[Prior | None]:
    """Leave one participant out: per participant the prior without anybody of that person
    (neither voice, neither model variant). ValueError if that leaves nobody."""
    if prior is None:
        return [None for _ in participants]
    out: list[Prior | None] = []
    for p in participants:
        person = person_of(p.id, p.voice)
        held_out = prior.without(person)
        if held_out is None:
            raise RobopatientError(f"--cv lopo: the prior has nobody but {person}; give more participants")
        out.append(held_out)
    return out


def _is_prior_file(path: Path) -> bool:
    try:
        return files.read_json(path, "prior").get("schema") == SCHEMA
    except (InputError, AttributeError):
        return False


def prior_logits(p: np.ndarray, scale: float) -> np.ndarray:
    """Centred logits scale x (p - mean p): the start a policy head takes from population P(Agree)."""
    return scale * (p - p.mean())


def mean_reward(p_agree: float, reward_agree: float, reward_disagree: float) -> float:
    """The expected reward of answers agreeing with probability p_agree."""
    return reward_disagree + p_agree * (reward_agree - reward_disagree)
