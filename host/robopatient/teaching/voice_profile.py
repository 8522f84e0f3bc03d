"""Voice profiles: which sound (track, amplitude, pitch) the patient makes at which pain.

One JSON file per voice, plain data (nothing in it is code)::

    {"schema": "robopatient.voice_profile/1", "voice": "female", "source": "preset",
     "points": [{"pain": 20, "amplitude": 0.111, "pitch": 1.0}, ...],
     "tracks": {"mild": 3, "moderate": 4, "severe": 5}}

A level sound uses the level's track (`tracks`, or the bank's graded set through
`VoiceBank.level_track` when absent) and the (amplitude, pitch) of the point nearest in pain to
the level's threshold. A study session's learned mapping (force -> amplitude, pitch per voice)
becomes a profile with pain = intensity_per_n x force (the study's PI = 5 x F).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robopatient import files
from robopatient.audio.bank import PAIN_LEVELS
from robopatient.errors import InputError, RobopatientError

SCHEMA = "robopatient.voice_profile/1"


class ProfileError(RobopatientError):
    """A voice profile file that cannot be used; the message names the file and the key."""

    def __init__(self, path: str | Path, message: str):
        self.path = Path(path)
        super().__init__(f"{path}: {message}")


@dataclass(frozen=True)
class ProfilePoint:
    pain: float
    amplitude: float
    pitch: float


@dataclass(frozen=True)
class VoiceProfile:
    voice: str
    points: tuple[ProfilePoint, ...]
    tracks: dict[str, int] = field(default_factory=dict)  # level -> track; absent: the bank's level_track
    source: str = "preset"

    def point_for(self, pain: float) -> ProfilePoint:
        return min(self.points, key=lambda p: abs(p.pain - pain))

    def level_sounds(self, bank, thresholds) -> dict[str, tuple[int, float, float]]:
        """Level -> (track, amplitude, pitch) for a bank (`audio.bank.VoiceBank`)."""
        out = {}
        for level, pain in zip(PAIN_LEVELS, thresholds):
            track = self.tracks.get(level)
            if track is None:
                track = bank.level_track(self.voice, level)
            p = self.point_for(float(pain))
            out[level] = (int(track), p.amplitude, p.pitch)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "voice": self.voice, "source": self.source,
                "points": [{"pain": p.pain, "amplitude": p.amplitude, "pitch": p.pitch} for p in self.points],
                "tracks": dict(self.tracks)}


def preset(voice: str) -> VoiceProfile:
    """The default: the graded tracks, louder with the level, at their recorded pitch."""
    return VoiceProfile(voice, (ProfilePoint(20.0, 1 / 9, 1.0), ProfilePoint(45.0, 1 / 3, 1.0),
                                ProfilePoint(70.0, 1.0, 1.0)))


def profile_from_mapping(voice: str, rows, intensity_per_n: float = 5.0, source: str = "") -> VoiceProfile:
    """Rows of (force N, amplitude, pitch) -> a profile with pain = intensity_per_n x force."""
    points = tuple(ProfilePoint(min(100.0, intensity_per_n * float(f)), float(a), float(p)) for f, a, p in rows)
    if not points:
        raise RobopatientError(f"no learned mapping rows for voice {voice!r}")
    return VoiceProfile(voice, points, {}, source or "study mapping")


def _number(value: Any, path: Path, key: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (lo <= value <= hi):
        raise ProfileError(path, f"{key}: expected a number from {lo:g} to {hi:g}, got {value!r}")
    if not math.isfinite(value):
        raise ProfileError(path, f"{key}: {value!r} is not finite")
    return float(value)


def profile_from_dict(data: Any, path: str | Path = "<profile>") -> VoiceProfile:
    path = Path(path)
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise ProfileError(path, f"expected a JSON object with schema {SCHEMA!r}")
    voice = data.get("voice")
    if not isinstance(voice, str) or not voice:
        raise ProfileError(path, f"voice: expected a voice name, got {voice!r}")
    raw = data.get("points")
    if not isinstance(raw, list) or not raw:
        raise ProfileError(path, "points: expected a non-empty list")
    points = []
    for i, p in enumerate(raw):
        if not isinstance(p, dict):
            raise ProfileError(path, f"points[{i}]: expected an object with pain, amplitude, pitch")
        points.append(ProfilePoint(_number(p.get("pain"), path, f"points[{i}].pain", 0.0, 100.0),
                                   _number(p.get("amplitude"), path, f"points[{i}].amplitude", 0.0, 1.0),
                                   _number(p.get("pitch"), path, f"points[{i}].pitch", 0.25, 4.0)))
    tracks = data.get("tracks", {})
    if not isinstance(tracks, dict) or any(k not in PAIN_LEVELS for k in tracks):
        raise ProfileError(path, f"tracks: expected an object with keys among {', '.join(PAIN_LEVELS)}")
    for k, v in tracks.items():
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ProfileError(path, f"tracks.{k}: expected a track index >= 0, got {v!r}")
    return VoiceProfile(voice, tuple(points), dict(tracks), str(data.get("source", path)))


def load_profile(path: str | Path) -> VoiceProfile:
    path = Path(path)
    try:
        data = files.read_json(path, "profile")
    except InputError as exc:
        raise ProfileError(path, f"cannot read the voice profile: {exc.detail()}") from exc
    return profile_from_dict(data, path)


def write_profile(path: str | Path, profile: VoiceProfile) -> None:
    """Atomically (a full disk leaves an earlier file whole; InputError names the path)."""
    files.save(path, (files.to_json(profile.to_dict(), indent=1, strict=True) + "\n").encode("utf-8"))


def profile_for(voice: str, profiles: dict[str, str]) -> VoiceProfile:
    """The configured profile of `voice` (teaching.profiles), else the preset."""
    path = profiles.get(voice)
    if not path:
        return preset(voice)
    profile = load_profile(path)
    if profile.voice != voice:
        raise ProfileError(path, f"voice: the profile is for {profile.voice!r}, not {voice!r}")
    return profile


def profile_from_study_session(folder: str | Path, voice: str) -> VoiceProfile:
    """The mapping a study session learned for `voice` (its mapping-<voice>.json), as a profile:
    pain = face.intensity_per_n of the session's config (the study's PI = 5 x F) x force."""
    from robopatient.records.mapping import mapping_name, read_mapping, read_session_facts
    data = read_mapping(folder, voice)
    meta = read_session_facts(folder)
    per_n = meta.get("config", {}).get("face", {}).get("intensity_per_n", 5.0)
    if isinstance(per_n, bool) or not isinstance(per_n, (int, float)) or not 0 < per_n < 1e6:
        raise ProfileError(Path(folder) / "session.json", f"config.face.intensity_per_n: {per_n!r} is not a "
                                                          "positive finite number")
    try:
        rows = [(r["force_n"], r["amplitude"], r["pitch"]) for r in data["rows"]]
        for f, a, p in rows:
            for v in (f, a, p):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise TypeError(f"{v!r} is not a finite number")
    except (KeyError, TypeError) as exc:
        raise ProfileError(Path(folder) / mapping_name(voice), f"rows: {exc}") from exc
    source = f"study session {meta.get('participant', '?')} ({Path(folder).name}), trial {data.get('seq', '?')}"
    try:
        profile = profile_from_mapping(voice, rows, float(per_n), source)
    except ValueError as exc:
        raise ProfileError(Path(folder) / mapping_name(voice), str(exc)) from exc
    # what `teach run` would refuse when it loads the file is refused here, before it is written
    return profile_from_dict(profile.to_dict(), Path(folder) / mapping_name(voice))
