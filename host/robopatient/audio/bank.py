"""Voice banks: per voice, the pain tracks as mono float arrays, from a folder of WAV files.

Two layouts load:

1. A bank folder with a manifest ``bank.toml`` (the default voices in ``sounds/`` use it)::

       schema = "robopatient.bank/1"
       name = "my lab's voices"
       level = "voice"            # optional: "voice" (default), "track" or "as-recorded"
       [voices]
       male = ["m1.wav", "m2.wav", "m3.wav"]      # track order = track index 0, 1, 2
       female = ["f1.wav", "f2.wav", "f3.wav"]

   An optional ``[levels]`` table names a graded set per voice for the teaching mode, in the
   order of `PAIN_LEVELS` (mild, moderate, severe)::

       [levels]
       male = ["m_mild.wav", "m_moderate.wav", "m_severe.wav"]

   These tracks are appended after the voice's study tracks (the study plays only the first
   `session.tracks`); `VoiceBank.level_track` gives their indices. A bank without levels (the
   study's) grades with its study tracks 0, 1, 2 (low, medium and high pain).

2. The reference study's layout, no manifest: ``painsound<voice><n>.wav`` (``painsoundmale1.wav``
   ... ``painsoundfemale3.wav``), tracks ordered by n.

Files may have any sample rate, bit depth and channel count that libsndfile reads (channels are
averaged to mono). Resampling to the output rate happens later, in `variants`, with soxr.

Level normalisation (`level`), so that amplitude 1 means the same loudness in every bank:
- ``"voice"``: each voice is scaled so that its loudest track has RMS `TARGET_RMS` (-20 dBFS);
  the tracks of a voice keep their recorded relative levels (a louder cry stays louder);
- ``"track"``: every track gets RMS `TARGET_RMS`;
- ``"as-recorded"``: the files' own levels (the reference played them so).
RMS is taken over the sounding part (20 ms frames within 40 dB of the loudest frame), so
leading and trailing silence do not count. Then, in every mode, the whole bank is scaled down by
one common factor if needed so that no peak exceeds `PEAK_LIMIT` (-6 dBFS): the headroom that
lets the player mix a cut voice's fade-out, a new voice and a cue without clipping.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robopatient.errors import InputError, RobopatientError
from robopatient.files import read_bytes, read_toml

MANIFEST = "bank.toml"
SCHEMA = "robopatient.bank/1"
TARGET_RMS = 0.1  # -20 dBFS
PEAK_LIMIT = 0.5  # -6 dBFS
LEVEL_MODES: tuple[str, ...] = ("voice", "track", "as-recorded")
PAIN_LEVELS: tuple[str, ...] = ("mild", "moderate", "severe")
STUDY_PATTERN = re.compile(r"^painsound([a-z]+)(\d+)\.wav$", re.IGNORECASE)


class BankError(RobopatientError):
    """A voice bank or sound file that cannot be used; the message names the file."""


@dataclass(frozen=True)
class Track:
    """One pain sound: mono float32 samples at `samplerate`, already level-normalised."""

    name: str
    samples: np.ndarray
    samplerate: int
    source: Path

    @property
    def duration_s(self) -> float:
        return len(self.samples) / self.samplerate


@dataclass(frozen=True)
class VoiceBank:
    name: str
    voices: dict[str, list[Track]]  # voice -> tracks in track-index order
    path: Path
    levels: dict[str, list[int]] = field(default_factory=dict)  # voice -> track per PAIN_LEVELS

    def level_track(self, voice: str, level: str) -> int:
        """Track index of a pain level (`PAIN_LEVELS`) for `voice`."""
        if level not in PAIN_LEVELS:
            raise BankError(f"pain level {level!r} is not one of {', '.join(PAIN_LEVELS)}")
        graded = self.levels.get(voice)
        if graded is not None:
            return graded[PAIN_LEVELS.index(level)]
        return min(PAIN_LEVELS.index(level), len(self.tracks(voice)) - 1)

    def tracks(self, voice: str) -> list[Track]:
        try:
            return self.voices[voice]
        except KeyError:
            raise BankError(f"bank {self.name!r} has no voice {voice!r}; "
                            f"voices: {', '.join(self.voices)}") from None


def default_bank_path() -> Path:
    """Folder of the default voices: package data (``robopatient/data/voices``), so an editable
    install, a wheel and a PyInstaller bundle (which collects the package's data) all have it."""
    return Path(__file__).resolve().parents[1] / "data" / "voices"


def read_wav(path: str | Path) -> tuple[np.ndarray, int]:
    """Mono float32 samples (channels averaged) and the file's sample rate; BankError if unusable."""
    import soundfile as sf  # libsndfile: any rate, bit depth and channel count it supports

    path = Path(path)
    if not path.is_file():
        raise BankError(f"sound file not found: {path}")
    try:  # through the input gate: a regular file within the size limit (a FIFO would block)
        raw = read_bytes(path, "sound")
    except InputError as exc:
        raise BankError(str(exc)) from exc
    try:
        data, rate = sf.read(io.BytesIO(raw), dtype="float32", always_2d=True)
    except (sf.LibsndfileError, RuntimeError) as exc:
        raise BankError(f"{path}: not a readable sound file ({exc})") from exc
    if data.shape[0] == 0:
        raise BankError(f"{path}: the file holds no samples")
    mono = data.mean(axis=1, dtype=np.float32) if data.shape[1] > 1 else data[:, 0].copy()
    if not np.all(np.isfinite(mono)):
        raise BankError(f"{path}: the file holds non-finite samples")
    if np.max(np.abs(mono)) == 0.0:
        raise BankError(f"{path}: the file is silent")
    return mono, int(rate)


def sounding_rms(x: np.ndarray, rate: int) -> float:
    """RMS over the 20 ms frames within 40 dB of the loudest one (ignores silence)."""
    n = max(1, int(0.02 * rate))
    frames = x[: len(x) // n * n].reshape(-1, n) if len(x) >= n else x.reshape(1, -1)
    energy = np.mean(frames.astype(np.float64) ** 2, axis=1)
    keep = energy >= energy.max() * 1e-4
    return float(np.sqrt(energy[keep].mean()))


def level_gains(rms: dict[str, list[float]], peaks: dict[str, list[float]],
                mode: str) -> dict[str, list[float]]:
    """Per-track gains for `mode` (see the module doc), with the common peak limit applied."""
    if mode == "voice":
        gains = {v: [TARGET_RMS / max(r)] * len(r) for v, r in rms.items()}
    elif mode == "track":
        gains = {v: [TARGET_RMS / x for x in r] for v, r in rms.items()}
    elif mode == "as-recorded":
        gains = {v: [1.0] * len(r) for v, r in rms.items()}
    else:
        raise BankError(f"level {mode!r} is not allowed; expected one of {', '.join(LEVEL_MODES)}")
    loudest = max(g * p for v in gains for g, p in zip(gains[v], peaks[v]))
    common = min(1.0, PEAK_LIMIT / loudest)
    return {v: [g * common for g in gs] for v, gs in gains.items()}


def build_bank(name: str, files: dict[str, list[Path]], level: str, path: Path,
               levels: dict[str, list[int]] | None = None) -> VoiceBank:
    """Read every file and normalise levels across the whole bank."""
    if not files or any(not f for f in files.values()):
        raise BankError(f"{path}: a bank needs at least one voice with at least one track")
    raw = {v: [read_wav(f) for f in fs] for v, fs in files.items()}
    rms = {v: [sounding_rms(x, r) for x, r in tracks] for v, tracks in raw.items()}
    peaks = {v: [float(np.max(np.abs(x))) for x, _ in tracks] for v, tracks in raw.items()}
    gains = level_gains(rms, peaks, level)
    voices = {
        v: [Track(f.stem, (x * np.float32(g)).astype(np.float32), r, f)
            for f, (x, r), g in zip(files[v], raw[v], gains[v])]
        for v in files
    }
    return VoiceBank(name, voices, path, levels or {})


def load_manifest_bank(manifest: Path) -> VoiceBank:
    try:
        doc = read_toml(manifest, "config")
    except InputError as exc:  # not readable, not regular, too big, not UTF-8, not TOML, too deep
        raise BankError(str(exc)) from exc
    if doc.get("schema") != SCHEMA:
        raise BankError(f"{manifest}: schema must be {SCHEMA!r}, got {doc.get('schema')!r}")
    unknown = set(doc) - {"schema", "name", "level", "voices", "levels", "licence", "description"}
    if unknown:
        raise BankError(f"{manifest}: unknown keys {', '.join(sorted(unknown))}")
    voices = doc.get("voices")
    if not isinstance(voices, dict) or not voices:
        raise BankError(f"{manifest}: [voices] must map each voice to a list of WAV files")
    files: dict[str, list[Path]] = {}
    for voice, names in voices.items():
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise BankError(f"{manifest}: voices.{voice} must be a list of file names")
        files[voice] = [manifest.parent / n for n in names]
    levels: dict[str, list[int]] = {}
    if not isinstance(doc.get("levels", {}), dict):
        raise BankError(f"{manifest}: [levels] must be a table mapping each voice to its graded WAV files")
    for voice, names in doc.get("levels", {}).items():
        if voice not in files:
            raise BankError(f"{manifest}: levels.{voice} names a voice that [voices] does not have")
        if not isinstance(names, list) or len(names) != len(PAIN_LEVELS) \
                or not all(isinstance(n, str) for n in names):
            raise BankError(f"{manifest}: levels.{voice} must list {len(PAIN_LEVELS)} WAV files "
                            f"({', '.join(PAIN_LEVELS)})")
        levels[voice] = list(range(len(files[voice]), len(files[voice]) + len(names)))
        files[voice] += [manifest.parent / n for n in names]
    return build_bank(str(doc.get("name", manifest.parent.name)), files,
                      str(doc.get("level", "voice")), manifest.parent, levels)


def study_layout(folder: Path) -> dict[str, list[Path]]:
    """The reference layout: painsound<voice><n>.wav -> {voice: [files by n]}."""
    found: dict[str, list[tuple[int, Path]]] = {}
    for f in folder.iterdir():
        m = STUDY_PATTERN.match(f.name)
        if m:
            found.setdefault(m.group(1).lower(), []).append((int(m.group(2)), f))
    return {v: [f for _, f in sorted(items)] for v, items in sorted(found.items())}


def load_bank(path: str | Path | None = None, level: str = "voice") -> VoiceBank:
    """A bank from a folder (manifest or study layout) or a manifest file; None: the default voices.

    `level` applies to the study layout (a manifest names its own)."""
    path = Path(path) if path else default_bank_path()
    if path.is_file() and path.suffix == ".toml":
        return load_manifest_bank(path)
    if not path.is_dir():
        raise BankError(f"voice bank not found: {path} (a folder with {MANIFEST}, "
                        f"or with painsound<voice><n>.wav files)")
    if (path / MANIFEST).is_file():
        return load_manifest_bank(path / MANIFEST)
    files = study_layout(path)
    if not files:
        raise BankError(f"{path}: no {MANIFEST} and no painsound<voice><n>.wav files")
    return build_bank(path.name, files, level, path)
