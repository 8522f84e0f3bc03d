"""The plan of a session: voice order, seeds, familiarisation and main-trial block schedule.

Everything here is a pure function of the config, the participant id and the seed, so a resumed
session rebuilds exactly the plan it started with (session.json also stores it, and resume
checks the two agree).

- Voice order: `session.voices`, rotated by (participant number - 1) when counterbalanced: with
  two voices, odd numbers start with the first voice and even numbers with the second.
- Main trials of a voice: blocks of `block_size` trials; each block has one (track, target)
  pair, the pairs following a random order of all tracks x targets (the study: 3 x 4 = 12
  blocks of 10 = 120 trials). More blocks than pairs take further random orders.
- Familiarisation (the study's `*_Pilot` tables): tracks in order, each for an equal share of
  the trials (1, 1, 2, 2, 3, 3), targets cycling through the list from a random start.
- Seeds: one SeedSequence from (session.seed, participant id); every random stream (schedule
  per voice, agent per voice, autopilot per trial attempt) is a named child of it.
"""

from __future__ import annotations

import re
import zlib
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from robopatient.config import ConfigError, SessionConfig

FAMILIARISATION = "familiarisation"
MAIN = "main"

# Names of the random streams (children of the session's SeedSequence).
STREAM_SCHEDULE, STREAM_AGENT, STREAM_AUTOPILOT = 1, 2, 3


@dataclass(frozen=True)
class PlannedTrial:
    seq: int  # 1-based position in the session
    voice: str
    voice_index: int  # 0-based position of the voice in the session order
    phase: str  # FAMILIARISATION or MAIN
    trial: int  # 1-based within (voice, phase): the reference format's Trial_No
    block: int  # 1-based block within (voice, phase)
    target_n: float
    track: int  # 1-based, the reference format's Pain_Sound
    before: tuple[str, ...] = ()  # pauses before this trial: "voice_switch", "familiarisation", "break"

    @property
    def familiarisation(self) -> bool:
        return self.phase == FAMILIARISATION

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["before"] = list(self.before)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "PlannedTrial":
        return cls(**{**d, "before": tuple(d.get("before", ()))})


def participant_number(participant_id: str) -> int | None:
    """The last run of digits in the id (`P7` -> 7, `S12_b` -> 12), or None."""
    found = re.findall(r"\d+", participant_id)
    return int(found[-1]) if found else None


def voice_order(config: SessionConfig, participant_id: str, override: list[str] | None = None) -> list[str]:
    """The voices in session order (see the module docstring)."""
    if override:
        unknown = [v for v in override if v not in config.voices]
        if unknown or len(set(override)) != len(override):
            raise ConfigError(f"voice order {override} must be distinct voices of session.voices "
                              f"{config.voices}")
        return list(override)
    if not config.counterbalance or len(config.voices) == 1:
        return list(config.voices)
    number = participant_number(participant_id)
    if number is None:
        raise ConfigError(f"participant id {participant_id!r} has no number, which counterbalancing "
                          "needs (e.g. P7); give one, set session.counterbalance = false, or give "
                          "the voice order")
    k = (number - 1) % len(config.voices)
    return list(config.voices[k:] + config.voices[:k])


def session_entropy(config: SessionConfig, participant_id: str) -> list[int]:
    """The root of every seed of this session: the config seed and the participant id."""
    return [int(config.seed) & 0xFFFFFFFF, zlib.crc32(participant_id.encode("utf-8"))]


def derive_seed(entropy: list[int], *path: int) -> int:
    """A 32-bit seed for the random stream named by `path` (e.g. STREAM_AGENT, voice index)."""
    return int(np.random.SeedSequence([*entropy, *path]).generate_state(1)[0])


def derive_rng(entropy: list[int], *path: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([*entropy, *path]))


def main_blocks(config: SessionConfig, rng: np.random.Generator) -> list[tuple[int, float]]:
    """(track, target) per main block, in order."""
    pairs = [(track, float(target)) for track in range(1, config.tracks + 1) for target in config.targets_n]
    n_blocks = -(-config.trials_per_voice // config.block_size)
    out: list[tuple[int, float]] = []
    while len(out) < n_blocks:
        out.extend(pairs[i] for i in rng.permutation(len(pairs)))
    return out[:n_blocks]


def familiarisation_trials(config: SessionConfig, rng: np.random.Generator) -> list[tuple[int, float]]:
    """(track, target) per familiarisation trial."""
    n = config.familiarisation_trials
    start = int(rng.integers(len(config.targets_n)))
    return [(1 + i * config.tracks // n, float(config.targets_n[(start + i) % len(config.targets_n)]))
            for i in range(n)]


def build_plan(config: SessionConfig, participant_id: str,
               voices: list[str] | None = None) -> list[PlannedTrial]:
    """Every trial of the session in order."""
    order = voice_order(config, participant_id, voices)
    entropy = session_entropy(config, participant_id)
    plan: list[PlannedTrial] = []
    for vi, voice in enumerate(order):
        # Seeded by the voice's name, not its position: a voice has the same schedule in
        # either order, so counterbalancing changes only the order.
        rng = derive_rng(entropy, STREAM_SCHEDULE, zlib.crc32(voice.encode("utf-8")))
        fam = familiarisation_trials(config, rng)
        blocks = main_blocks(config, rng)
        for i, (track, target) in enumerate(fam):
            before: tuple[str, ...] = (("voice_switch",) if vi and i == 0 else ()) + \
                (("familiarisation",) if i == 0 else ())
            plan.append(PlannedTrial(len(plan) + 1, voice, vi, FAMILIARISATION, i + 1, 1, target, track, before))
        for i in range(config.trials_per_voice):
            block = i // config.block_size
            track, target = blocks[block]
            before = ()
            if i == 0 and vi and not fam:
                before = ("voice_switch",)
            elif config.break_after_trial and i == config.break_after_trial:
                before = ("break",)
            plan.append(PlannedTrial(len(plan) + 1, voice, vi, MAIN, i + 1, block + 1, target, track, before))
    return plan
