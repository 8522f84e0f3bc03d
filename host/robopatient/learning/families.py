"""Simulated participants outside the logistic family the study's participant files are fitted in.

The fitted files (../shared/data/participants) are logistic in the level indices, and so is
the `bayes` agent's model: a check on those files alone would flatter it. These families are
not logistic, for robustness checks (`robopatient learn family`, then `bench learn`):

- `peaked`: P(Agree) is a bump around a preferred (pitch, amplitude in dB) anywhere in the box,
  the middle included, that moves with force: base + height x exp(-slope x d^2), d the distance
  in units of the box's sides. Sizes drawn so that the best sound beats the grid's mean by
  about what the study's participants show (oracle - random 0.1..0.3).
- `lookup`: a table with noise: every sound an effect of its own (no order, no smoothness),
  plus a small independent effect per force and sound.

Each person gets two voices (`<id>_Male`, `<id>_Female`) drawn independently, so that leave-
one-person-out holds out both, as with the study's files.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robopatient.learning.actions import amplitude_to_db
from robopatient.learning.participants import SCHEMA, parse_participant

FAMILIES = ("peaked", "lookup")
FORCES_N = (5.0, 10.0, 15.0, 20.0)
AMPLITUDES = (1.0, 1 / 3, 1 / 9, 1 / 27)
PITCHES = (0.7, 0.9, 1.1, 1.3)


def _peaked(rng: np.random.Generator) -> np.ndarray:
    db = np.array([amplitude_to_db(a) for a in AMPLITUDES])
    u_amp = (db - db.min()) / (db.max() - db.min())  # 0..1 over the box
    u_pitch = (np.array(PITCHES) - PITCHES[0]) / (PITCHES[-1] - PITCHES[0])
    start = rng.uniform(-0.1, 1.1, size=2)  # preferred (amplitude, pitch) at the lowest force
    end = np.clip(start + rng.normal(0.0, 0.35, size=2), -0.1, 1.1)  # ... and at the highest
    base, height, slope = rng.uniform(0.25, 0.55), rng.uniform(0.2, 0.4), rng.uniform(1.5, 5.0)
    table = np.empty((len(FORCES_N), len(AMPLITUDES), len(PITCHES)))
    for i in range(len(FORCES_N)):
        w = i / (len(FORCES_N) - 1)
        pa, pp = start + w * (end - start)
        d2 = (u_amp[:, None] - pa) ** 2 + (u_pitch[None, :] - pp) ** 2
        table[i] = base + height * np.exp(-slope * d2)
    return np.clip(table, 0.02, 0.98)


def _lookup(rng: np.random.Generator) -> np.ndarray:
    shape = (len(FORCES_N), len(AMPLITUDES), len(PITCHES))
    z = rng.normal(0.3, 0.5) + rng.normal(0.0, 0.6, size=shape[1:])[None] + rng.normal(0.0, 0.25, size=shape)
    return 1.0 / (1.0 + np.exp(-z))


def family_participant(kind: str, person: str, voice: str, rng: np.random.Generator) -> dict[str, Any]:
    """One participant of family `kind` as `robopatient.participant/1` data."""
    if kind not in FAMILIES:
        raise ValueError(f"unknown family {kind!r}; expected one of {', '.join(FAMILIES)}")
    table = _peaked(rng) if kind == "peaked" else _lookup(rng)
    return {"schema": SCHEMA, "id": f"{person}_{voice.capitalize()}", "voice": voice, "model": kind,
            "source": f"simulated, family {kind!r}", "forces_n": list(FORCES_N),
            "amplitudes": [round(a, 6) for a in AMPLITUDES], "pitches": list(PITCHES),
            "p_agree": np.round(table, 6).tolist(), "p_no_answer": round(float(rng.uniform(0.02, 0.15)), 4)}


def family(kind: str, persons: int, seed: int) -> list[dict[str, Any]]:
    """`persons` persons x two voices of family `kind`, reproducible from `seed` (validated)."""
    rng = np.random.default_rng([seed, FAMILIES.index(kind) if kind in FAMILIES else 0])
    width = max(2, int(math.log10(max(persons, 1))) + 1)
    out = []
    for k in range(persons):
        for voice in ("male", "female"):
            data = family_participant(kind, f"{kind[0].upper()}{k + 1:0{width}d}", voice, rng)
            parse_participant(data)  # what it writes, the loader takes
            out.append(data)
    return out
