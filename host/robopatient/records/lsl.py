"""Lab Streaming Layer outlets for research set-ups (pylsl; only when `[records.lsl] enabled`).

Two streams, as a lab recorder (LabRecorder -> XDF) expects them:

- `robopatient-force`, type `Force`, 7 float32 channels at the board's rate (nominal_srate = the
  source's configured rate; 0 = irregular while it is unknown), source_id `<source_id>-force`:

      force   N   the filtered total the session and the exam use (moving average, dead-band, floor)
      cell1   N   front left cell, calibrated and tared (before the moving average)
      cell2   N   front right
      cell3   N   back right
      cell4   N   back left
      cop_x   mm  centre of pressure from the plate's centre; NaN while the force is at the floor
      cop_y   mm

  The channels are described in `desc/channels/channel` (label, unit, type) and the plate in
  `desc/acquisition`. Each sample's time stamp is its device time mapped to LSL time
  (`ClockMap`): a time stamp says when the board sampled, not when the host read it.

- `robopatient-markers`, type `Markers`, one string channel, irregular rate, source_id
  `<source_id>-markers`: one JSON object per event, `{"app": "study"|"teach", "event": ..., ...}`:
  `sound` (a pain sound was called: its variant; stamped the moment the engine calls the
  player), `crossing` (the study's target force reached; stamped with the crossing frame's device
  time), `answer`, `state`, `pain` ... (every engine event, with its fields).

The engines are not changed: `TappedPipeline` wraps the pipeline an engine is given and hands each
processed block to the force outlet, and the marker listener is an ordinary event-feed listener,
called in the engine's thread right after the event (for a sound, right after `player.trigger`).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Callable

import numpy as np

from robopatient import files
from robopatient.config import Config, LslConfig
from robopatient.signal.pipeline import ForceBlock

FORCE_NAME = "robopatient-force"
MARKER_NAME = "robopatient-markers"
CHANNELS = (("force", "N", "Force"), ("cell1", "N", "Force"), ("cell2", "N", "Force"), ("cell3", "N", "Force"),
            ("cell4", "N", "Force"), ("cop_x", "mm", "Position"), ("cop_y", "mm", "Position"))
# For benchmarks and tests on one machine: discovery and data on the loopback interface only.
LOOPBACK_CFG = """[ports]
IPv6 = disable
[multicast]
ResolveScope = machine
AddressesOverride = {127.0.0.1}
TTLOverride = 0
[lab]
KnownPeers = {127.0.0.1}
[log]
level = -3
"""
CLOCK_WINDOW_S = 10.0  # the offset is the least delay seen in this long: drift of 100 ppm moves it 1 ms
CLOCK_RESET_S = 1.0  # a jump larger than this (the board restarted its clock) starts a new estimate


class ClockMap:
    """Device time -> LSL time. Each block gives a candidate offset (LSL time on arrival minus the
    device time of its last sample); the least one within CLOCK_WINDOW_S is the one with the least
    transport delay and is used. On a virtual clock (faster than real time) the first offset stays."""

    def __init__(self, fixed: bool = False):
        self.fixed = fixed
        self._window: deque[tuple[float, float]] = deque()
        self.offset: float | None = None

    def update(self, now_lsl: float, t_device_last: float) -> float:
        candidate = now_lsl - t_device_last
        if self.fixed and self.offset is not None:
            return self.offset
        if self.offset is not None and abs(candidate - self.offset) > CLOCK_RESET_S:
            self._window.clear()
        self._window.append((now_lsl, candidate))
        while self._window and self._window[0][0] < now_lsl - CLOCK_WINDOW_S:
            self._window.popleft()
        self.offset = min(c for _, c in self._window)
        return self.offset


class LslStreams:
    """The two outlets. `push_block` from the acquisition thread; `marker` from any thread."""

    def __init__(self, config: LslConfig, mode: str, rate_hz: Callable[[], float] | float = 0.0,
                 virtual: bool = False):
        import pylsl  # only here: nothing loads liblsl unless LSL is enabled

        self._lsl = pylsl
        self.config = config
        self.mode = mode
        self._rate = rate_hz
        self.clock = ClockMap(fixed=virtual)
        self.errors: deque[str] = deque(maxlen=100)  # pushes that failed (the engines never see them)
        self.force: Any = None
        info = pylsl.StreamInfo(MARKER_NAME, "Markers", 1, pylsl.IRREGULAR_RATE, pylsl.cf_string,
                                config.source_id + "-markers")
        info.desc().append_child_value("manufacturer", "Robopatient")
        self.markers = pylsl.StreamOutlet(info)
        if (rate_hz() if callable(rate_hz) else rate_hz) > 0:  # known now: a recorder sees both streams at once
            self._open_force()

    def _open_force(self) -> None:
        rate = self._rate() if callable(self._rate) else self._rate
        pylsl = self._lsl
        info = pylsl.StreamInfo(FORCE_NAME, "Force", len(CHANNELS), float(rate or 0.0), pylsl.cf_float32,
                                self.config.source_id + "-force")
        desc = info.desc()
        desc.append_child_value("manufacturer", "Robopatient")
        channels = desc.append_child("channels")
        for label, unit, kind in CHANNELS:
            ch = channels.append_child("channel")
            ch.append_child_value("label", label)
            ch.append_child_value("unit", unit)
            ch.append_child_value("type", kind)
        acq = desc.append_child("acquisition")
        acq.append_child_value("cells", "four load cells at the plate's corners (front left, front right, "
                                        "back right, back left)")
        acq.append_child_value("time_stamps", "device time mapped to LSL time")
        self.force = pylsl.StreamOutlet(info, 0, 360)

    def push_block(self, block: ForceBlock) -> None:
        if not len(block):
            return
        if self.force is None:
            self._open_force()
        offset = self.clock.update(self._lsl.local_clock(), float(block.t_device_s[-1]))
        data = np.column_stack([block.filtered_n, block.cells_n, block.cop_mm]).astype(np.float32)
        try:
            self.force.push_chunk(data, (block.t_device_s + offset).tolist())
        except Exception as exc:  # as for markers: the acquisition goes on
            self.errors.append(f"force: {exc!r}")

    def marker(self, event: str, data: dict[str, Any] | None = None, when: float | None = None) -> None:
        """One marker, stamped now (or at `when`, LSL time); `app` and `event` name it."""
        if self.markers is None:
            return
        text = files.to_json(_plain({**(data or {}), "app": self.mode, "event": event}), strict=True)
        try:  # called in the engine's thread: a failing outlet must not stop a session or an exam
            self.markers.push_sample([text], self._lsl.local_clock() if when is None else when)
        except Exception as exc:
            self.errors.append(f"marker: {exc!r}")

    def device_time(self, t_device_s: float) -> float | None:
        """A device time as LSL time (None before the first block)."""
        return None if self.clock.offset is None else t_device_s + self.clock.offset

    def close(self) -> None:
        self.force = None
        self.markers = None


def _plain(o: Any) -> Any:
    """JSON-ready at any depth: numpy scalars as numbers, NaN and infinity as null, the rest as text."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if isinstance(o, (np.floating, np.integer)):
        o = o.item()
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if o is None or isinstance(o, (str, int, bool)):
        return o
    return str(o)


def open_streams(config: Config, source: Any, mode: str, virtual: bool = False) -> LslStreams | None:
    """The outlets when `[records.lsl] enabled`, else None (and pylsl is not even imported)."""
    if not config.records.lsl.enabled:
        return None
    return LslStreams(config.records.lsl, mode, lambda: source.status().configured_rate_hz, virtual)


def tapped_pipeline(config: Config, source: Any, streams: LslStreams | None) -> Any:
    """The engine's usual pipeline, tapped for the force outlet when there are streams."""
    from robopatient.signal import make_pipeline

    pipeline = make_pipeline(config, source)
    return pipeline if streams is None else TappedPipeline(pipeline, streams.push_block)


class TappedPipeline:
    """A pipeline that also hands each processed block to `tap` (the force outlet)."""

    def __init__(self, inner: Any, tap: Callable[[ForceBlock], None]):
        self._inner = inner
        self._tap = tap

    def process(self, raw: Any) -> ForceBlock:
        block = self._inner.process(raw)
        self._tap(block)
        return block

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def exam_listener(streams: LslStreams, sounds: dict[str, Any]) -> Callable[[Any], None]:
    """Markers from a teaching exam's events (ExamEvent: t_s, kind, data)."""
    def on_event(ev: Any) -> None:
        if ev.kind == "pain":
            pain = ev.data.get("event", {})
            variant = sounds.get(pain.get("level"))
            streams.marker("sound", {"t_s": ev.t_s, "level": pain.get("level"), "trigger": pain.get("kind"),
                                     "variant": list(variant) if variant is not None else None,
                                     "pain": pain.get("pain"), "region": pain.get("region")})
            return
        data = dict(ev.data)
        if ev.kind == "input" and data.get("input") == "answer" and not data.get("ignored"):
            value = data.get("value")  # the conclusion: {kind: none | regions | generalised, regions, signs}
            if isinstance(value, dict):
                kind = value.get("kind")
                region = (value.get("regions") or [None])[0] if kind == "regions" else (
                    None if kind == "none" else kind)
                streams.marker("answer", {"t_s": ev.t_s, "region": region, **value})
            else:
                streams.marker("answer", {"t_s": ev.t_s, "region": value})
            return
        streams.marker(ev.kind, {"t_s": ev.t_s, **data})
    return on_event


def session_listener(streams: LslStreams) -> Callable[[Any], None]:
    """Markers from a study session's events (SessionEvent: t, kind, data)."""
    def on_event(ev: Any) -> None:
        data = dict(ev.data)
        if ev.kind == "trigger":  # the sound call: stamped now; the crossing at its frame's device time
            streams.marker("sound", {k: data.get(k) for k in ("seq", "attempt", "amplitude", "pitch", "force_n")})
            t_dev = data.get("t_device_s")
            when = streams.device_time(t_dev) if isinstance(t_dev, float) else None
            streams.marker("crossing", {"seq": data.get("seq"), "force_n": data.get("force_n"), "t_device_s": t_dev},
                           when)
            return
        if ev.kind == "update":  # the learner's diagnostics: not an event in the trial's time line
            return
        streams.marker(ev.kind, data)
    return on_event
