"""The pain-sound player: variants rendered at start, one output stream, O(1) triggers.

`open_player(config, bank)` renders every discrete variant of every voice of the bank and the
cues, then opens the backend:

- ``"sounddevice"``: one PortAudio output stream, opened once; its callback drains the trigger
  queue, mixes voices and cues (`mixer.Mixer`) and stamps each started sound with its output
  time: ``time.monotonic()`` in the callback + (outputBufferDacTime - currentTime) from the
  callback's timing info, i.e. when the block's first sample reaches the DAC (host monotonic
  clock). Host APIs that leave the timing info at 0 fall back to the stream's reported latency.
- ``"none"``: no sound; keeps the timing of a stream of the same block size on the monotonic
  clock (a sound "starts" at the next block boundary plus one block).

`trigger()` may be called from any thread (the acquisition thread). It allocates no buffer and
no container: it takes a lock held for a few assignments, writes the variant's pre-rendered
array into a fixed ring and returns a `Trigger` taken from a fixed ring of `QUEUE` objects,
recycled after `QUEUE` further triggers (read its onset before then; a session triggers once per
trial). The callback never waits for that lock: if it is held at that instant the request is
taken one block later.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from robopatient.audio.bank import VoiceBank, load_bank
from robopatient.audio.cues import CUES, render_cues
from robopatient.audio.mixer import CUE, VOICE, Mixer
from robopatient.audio.variants import (
    VariantGrid,
    VariantKey,
    render_grid,
    render_variant,
)
from robopatient.config import AudioConfig, ConfigError
from robopatient.hardware import HardwareUnavailable

QUEUE = 256  # power of two: ring index = counter & (QUEUE - 1)
STOP = -2  # Trigger.key of a stop request
CUE_KEY = -1  # Trigger.key of a cue


class AudioDeviceError(HardwareUnavailable):
    """No usable output device (the message lists the devices found; its first line is the cause)."""

    def cause(self) -> str:
        """What is missing, without the list of devices."""
        return str(self).splitlines()[0].split(" Devices found:")[0].rstrip(". ")

    def line(self) -> str:
        """The cause and the remedy in one line."""
        return (f"{self.cause()}; connect a sound card, choose one with audio.device, or run silent: "
                "audio backend 'none' (--audio none), or audio.missing = \"silent\"")

class Trigger:
    """One requested sound. `onset_monotonic()` gives when its first sample is output."""

    __slots__ = ("key", "name", "serial", "t_trigger", "duration_s", "onset_frame", "dropped",
                 "_onset", "_event")

    def __init__(self) -> None:
        self.key = 0  # variant id; CUE_KEY for a cue, STOP for a stop request
        self.name = ""  # cue name, or "" for a variant
        self.serial = -1  # n-th trigger of this player
        self.t_trigger = math.nan  # time.monotonic() when trigger() was called
        self.duration_s = 0.0
        self.onset_frame = -1  # output-stream frame of the first sample
        self.dropped = False
        self._onset = math.nan
        self._event = threading.Event()

    def _arm(self, key: int, name: str, serial: int, now: float, duration_s: float) -> None:
        self._event.clear()
        self.key, self.name, self.serial, self.t_trigger = key, name, serial, now
        self.duration_s, self.onset_frame, self.dropped, self._onset = duration_s, -1, False, math.nan

    def _fire(self, onset: float, frame: int) -> None:
        self._onset, self.onset_frame = onset, frame
        self._event.set()

    def onset_monotonic(self, timeout: float | None = 1.0) -> float | None:
        """Output time of the first sample (time.monotonic() clock); None if not yet known
        within `timeout` seconds or the request was dropped."""
        if not self._event.wait(timeout) or self.dropped:
            return None
        return self._onset

    @property
    def started(self) -> bool:
        return self._event.is_set() and not self.dropped

    def __repr__(self) -> str:
        return (f"Trigger(key={self.key}, serial={self.serial}, t_trigger={self.t_trigger:.6f}, "
                f"onset={self._onset:.6f}, dropped={self.dropped})")


class Player:
    """Variants, voices and the trigger API; a backend subclass delivers the sound."""

    backend = ""
    QUEUE = QUEUE  # triggers in flight; a Trigger object is reused after QUEUE more triggers

    def __init__(self, config: AudioConfig, bank: VoiceBank) -> None:
        self.config = config
        self.bank = bank
        self.samplerate = int(config.samplerate)
        self._cut = config.retrigger == "cut"
        t0 = time.perf_counter()
        self.grids: dict[str, VariantGrid] = {}
        self._rendered: dict[str, list[np.ndarray]] = {}
        for voice, tracks in bank.voices.items():
            grid = VariantGrid(tuple(config.amplitudes), tuple(config.pitches), len(tracks))
            self.grids[voice] = grid
            self._rendered[voice] = render_grid([(t.samples, t.samplerate) for t in tracks], grid,
                                                self.samplerate, config.pitch_mode)
        self._cues = render_cues(self.samplerate)
        self.render_s = time.perf_counter() - t0  # time to render every variant and cue
        self._lock = threading.Lock()
        self._triggers = [Trigger() for _ in range(QUEUE)]
        self._written = 0
        self._next_slot = 0
        self._voice = ""
        self._table: list[np.ndarray | None] = []
        self.set_voice(next(iter(bank.voices)))

    # ---------------------------------------------------------------- voices and variants

    @property
    def voices(self) -> list[str]:
        return list(self.bank.voices)

    @property
    def voice(self) -> str:
        return self._voice

    @property
    def grid(self) -> VariantGrid:
        """The discrete grid of the current voice."""
        return self.grids[self._voice]

    def set_voice(self, voice: str) -> None:
        """Make `voice` current (O(1): its variants were rendered at start). Sounds already
        playing finish; continuous variants prepared for the previous voice are dropped."""
        rendered = self._rendered.get(voice)
        if rendered is None:
            raise KeyError(f"voice {voice!r} is not in bank {self.bank.name!r}; voices: "
                           f"{', '.join(self.bank.voices)}")
        self._table = list(rendered) + [None] * self.config.continuous_slots
        self._voice = voice
        self._next_slot = 0

    def variant_id(self, track: int, amplitude_index: int, pitch_index: int) -> int:
        """Id of a discrete variant of the current voice (see `VariantGrid.index`)."""
        return self.grid.index(track, amplitude_index, pitch_index)

    def key(self, variant_id: int) -> VariantKey:
        grid = self.grid
        if variant_id < grid.size:
            return grid.key(variant_id)
        raise IndexError(f"variant id {variant_id} is a continuous slot; keep the key you prepared")

    def variant(self, variant_id: int) -> np.ndarray:
        """The rendered samples of a variant of the current voice (float32, at samplerate)."""
        table = self._table  # one read: set_voice may swap it from another thread
        src = table[variant_id] if 0 <= variant_id < len(table) else None
        if src is None:
            raise IndexError(f"variant id {variant_id} is not rendered for voice {self._voice!r}")
        return src

    def prepare(self, track: int, amplitude: float, pitch: float) -> int:
        """Variant id for any (track, amplitude, pitch) of the current voice. Grid values return
        the pre-rendered id at once; other values (continuous actions) are rendered here, in the
        caller's thread, into one of `continuous_slots` recycled slots: call it before the trial,
        never at the threshold."""
        grid = self.grid
        found = grid.find(track, amplitude, pitch)
        if found is not None:
            return found
        if not 0 <= track < grid.tracks:
            raise IndexError(f"track {track} is outside 0..{grid.tracks - 1}")
        if self.config.continuous_slots == 0:
            raise ValueError(f"({amplitude}, {pitch}) is not on the grid and audio.continuous_slots is 0")
        t = self.bank.tracks(self._voice)[track]
        samples = render_variant(t.samples, t.samplerate, amplitude, pitch, self.samplerate,
                                 self.config.pitch_mode)
        slot = grid.size + self._next_slot
        self._next_slot = (self._next_slot + 1) % self.config.continuous_slots
        self._table[slot] = samples
        return slot

    # ---------------------------------------------------------------- triggering

    def trigger(self, variant_id: int) -> Trigger:
        """Start a variant of the current voice; thread-safe, O(1), no signal processing."""
        return self._enqueue(self.variant(variant_id), VOICE, variant_id, "")

    def play_cue(self, name: str) -> Trigger:
        """Play a protocol cue (see `cues.CUES`); a new cue cuts the previous one."""
        src = self._cues.get(name)
        if src is None:
            raise KeyError(f"unknown cue {name!r}; cues: {', '.join(CUES)}")
        return self._enqueue(src, CUE, CUE_KEY, name)

    def stop(self) -> Trigger:
        """Fade out every sound (voices and cues)."""
        return self._enqueue(None, VOICE, STOP, "")

    def _arm_next(self, key: int, name: str, now: float, frames: int) -> tuple[int, Trigger]:
        """Under self._lock: the next ring slot and its armed Trigger."""
        i = self._written & (QUEUE - 1)
        tr = self._triggers[i]
        tr._arm(key, name, self._written, now, frames / self.samplerate)
        self._written += 1
        return i, tr

    def _enqueue(self, src: np.ndarray | None, bus: int, key: int, name: str) -> Trigger:
        raise NotImplementedError

    @property
    def latency_s(self) -> float:
        """The output latency the backend reports (seconds)."""
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self) -> "Player":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class SilentPlayer(Player):
    """Backend ``none``: nothing is played; onsets follow a virtual stream's block clock."""

    backend = "none"

    def __init__(self, config: AudioConfig, bank: VoiceBank) -> None:
        super().__init__(config, bank)
        self._period = (config.blocksize or 256) / self.samplerate
        self._t0 = time.monotonic()

    @property
    def latency_s(self) -> float:
        return self._period

    def _enqueue(self, src: np.ndarray | None, bus: int, key: int, name: str) -> Trigger:
        now = time.monotonic()
        block = math.ceil((now - self._t0) / self._period)
        with self._lock:
            _, tr = self._arm_next(key, name, now, 0 if src is None else len(src))
            tr._fire(self._t0 + (block + 1) * self._period,
                     block * int(round(self._period * self.samplerate)))
        return tr


def output_devices_text(sd: Any) -> str:
    """Every device PortAudio sees, one per line (index, name, host API, channels)."""
    try:
        devices = sd.query_devices()
        apis = sd.query_hostapis()
    except Exception as exc:  # PortAudio itself failing: say so instead of listing
        return f"  (cannot list devices: {exc})"
    if len(devices) == 0:
        return "  (none)"
    return "\n".join(f"  {i}: {d['name']} [{apis[d['hostapi']]['name']}] "
                     f"{d['max_output_channels']} out, {d['max_input_channels']} in"
                     for i, d in enumerate(devices))


def select_output_device(sd: Any, spec: str) -> int:
    """Index of the output device named by `spec` ("" default, an index, or part of a name)."""
    devices = sd.query_devices()
    outputs = [i for i, d in enumerate(devices) if d["max_output_channels"] > 0]
    hint = "\nUse audio backend 'none' (--audio none) to run silently with the same timing."
    if not outputs:
        raise AudioDeviceError("no audio output device found. Devices found:\n"
                               + output_devices_text(sd) + hint)
    if spec == "":
        default = sd.default.device[1]
        return default if default in outputs else outputs[0]
    if spec.isdigit():
        if int(spec) in outputs:
            return int(spec)
    else:
        for i in outputs:
            if spec.lower() in devices[i]["name"].lower():
                return i
    raise AudioDeviceError(f"audio output device {spec!r} not found. Devices found:\n"
                           + output_devices_text(sd) + hint)


class StreamPlayer(Player):
    """Backend ``sounddevice``: one PortAudio output stream and its mixing callback."""

    backend = "sounddevice"

    def __init__(self, config: AudioConfig, bank: VoiceBank) -> None:
        super().__init__(config, bank)
        try:
            import sounddevice as sd
        except OSError as exc:  # the PortAudio library itself is missing
            raise AudioDeviceError(f"PortAudio is not available ({exc}); install libportaudio2, "
                                   "or use audio backend 'none' (--audio none)") from exc
        self.device = select_output_device(sd, config.device)
        info = sd.query_devices(self.device)
        self.device_name = str(info["name"])
        channels = min(config.channels, int(info["max_output_channels"]))
        self._ring_src: list[np.ndarray | None] = [None] * QUEUE
        self._ring_bus = [VOICE] * QUEUE
        self._read = 0
        self._frames = 0  # frames output since the stream started
        self.underflows = 0
        self._mixer = Mixer(int(round(config.fade_ms * 1e-3 * self.samplerate)),
                            max_frames=max(8192, config.blocksize))
        self._mono = np.zeros(max(8192, config.blocksize), np.float32)
        try:
            self._stream = sd.OutputStream(samplerate=self.samplerate, blocksize=config.blocksize,
                                           device=self.device, channels=channels, dtype="float32",
                                           latency=config.latency, callback=self._callback)
            self._stream.start()
        except sd.PortAudioError as exc:
            raise AudioDeviceError(f"cannot open audio output {self.device_name!r}: {exc}. "
                                   "Devices found:\n" + output_devices_text(sd)) from exc
        self._nominal_latency = float(self._stream.latency)

    @property
    def latency_s(self) -> float:
        return self._nominal_latency

    @property
    def running(self) -> bool:
        return bool(self._stream.active)

    @property
    def frames_output(self) -> int:
        return self._frames

    def _enqueue(self, src: np.ndarray | None, bus: int, key: int, name: str) -> Trigger:
        now = time.monotonic()
        with self._lock:
            if self._written - self._read >= QUEUE:  # the callback is not running
                tr = Trigger()
                tr._arm(key, name, -1, now, 0.0)
                tr.dropped = True
                tr._event.set()
                return tr
            i, tr = self._arm_next(key, name, now, 0 if src is None else len(src))
            self._ring_src[i] = src
            self._ring_bus[i] = bus
        return tr

    def _drain(self, onset: float) -> None:
        if not self._lock.acquire(blocking=False):
            return  # a trigger() is mid-write: take it next block rather than wait here
        try:
            while self._read != self._written:
                i = self._read & (QUEUE - 1)
                src = self._ring_src[i]
                self._ring_src[i] = None
                tr = self._triggers[i]
                if src is None:
                    self._mixer.fade_out(None)
                else:
                    bus = self._ring_bus[i]
                    self._mixer.start(src, bus, cut=self._cut or bus == CUE)
                tr._fire(onset, self._frames)
                self._read += 1
        finally:
            self._lock.release()

    def _callback(self, outdata: np.ndarray, frames: int, time_info: Any, status: Any) -> None:
        now = time.monotonic()
        if status.output_underflow:
            self.underflows += 1
        latency = time_info.outputBufferDacTime - time_info.currentTime
        if time_info.currentTime <= 0 or not 0 <= latency < 1.0:
            latency = self._nominal_latency
        self._drain(now + latency)
        if frames > len(self._mono):
            self._mono = np.zeros(frames, np.float32)
        mono = self._mono[:frames]
        self._mixer.render(mono)
        outdata[:] = mono[:, None]
        self._frames += frames

    def close(self) -> None:
        stream = getattr(self, "_stream", None)
        if stream is not None:
            stream.close()
            self._stream = None


def open_output(config: AudioConfig, notices: list[str], bank: VoiceBank | str | Path | None = None) -> Player:
    """The player by the one rule for a missing sound card (`audio.missing`): "silent" opens the silent
    backend and appends a notice for the user to `notices`; "refuse" raises AudioDeviceError. A
    command given `--audio sounddevice` asked for the sound card: it passes missing="refuse"."""
    try:
        return open_player(config, bank)
    except AudioDeviceError as exc:
        if config.missing == "refuse":
            raise
        notices.append(f"{exc.cause()}: running silent (audio.missing = \"refuse\" refuses instead)")
        return open_player(dataclasses.replace(config, backend="none"), bank)


def open_player(config: AudioConfig | None = None, bank: VoiceBank | str | Path | None = None) -> Player:
    """Render the bank's variants and open the configured backend.

    `bank`: a loaded VoiceBank, a bank path, or None for `config.bank` (empty: default voices).
    Raises AudioDeviceError (listing the devices found) when no output can be opened."""
    config = config or AudioConfig()
    if not isinstance(bank, VoiceBank):
        bank = load_bank(bank or config.bank or None)
    if config.backend == "none":
        return SilentPlayer(config, bank)
    if config.backend == "sounddevice":
        return StreamPlayer(config, bank)
    raise ConfigError(f"audio.backend: {config.backend!r} is not 'sounddevice' or 'none'")


__all__ = ["AudioDeviceError", "Player", "SilentPlayer", "StreamPlayer", "Trigger", "open_output", "open_player",
           "select_output_device"]
