"""The one typed configuration: dataclasses with the reference study's numbers as defaults.

A TOML file overrides any subset, e.g.::

    [signal]
    moving_average_s = 0.02
    [session]
    trials_per_voice = 120

`load_config(path)` validates every key against these dataclasses: an unknown key, a wrong
type or a value outside a `Literal` fails with `ConfigError` naming the key and what is allowed.
Each package owns its section; nothing else defines configuration.
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal


class ConfigError(ValueError):
    """An invalid configuration file or value; the message names the key."""


# --------------------------------------------------------------------------- plate and acquisition


@dataclass
class PlateConfig:
    """Geometry of the force plate (reference: 250 x 250 mm acrylic, cells 246 mm apart)."""

    # Cell positions (x, y) in mm from the plate centre, in channel order 1..4:
    # 1 front-left, 2 front-right, 3 back-right, 4 back-left (see hardware/README.md).
    cell_positions_mm: list[list[float]] = field(
        default_factory=lambda: [[-123.0, -123.0], [123.0, -123.0], [123.0, 123.0], [-123.0, 123.0]])
    plate_size_mm: float = 250.0
    cell_capacity_kg: float = 20.0


@dataclass
class SerialConfig:
    port: str = ""  # empty: find the board by USB id or by its INFO reply
    baudrate: int = 500_000
    # USB (vid, pid) pairs of the usual Nano/Uno bridges: CH340, FTDI FT232R, ATmega16U2 (Uno).
    usb_ids: list[list[int]] = field(
        default_factory=lambda: [[0x1A86, 0x7523], [0x0403, 0x6001], [0x2341, 0x0043], [0x2341, 0x0001]])
    reconnect_initial_s: float = 0.1
    reconnect_max_s: float = 2.0
    read_timeout_s: float = 0.05


@dataclass
class NidaqConfig:
    """The original lab set-up: NI USB-6212, ai1..ai4, +-0.2 V, 1 kHz."""

    device: str = "Dev1"
    channels: list[str] = field(default_factory=lambda: ["ai1", "ai2", "ai3", "ai4"])
    range_v: float = 0.2
    rate_hz: float = 1000.0
    read_block: int = 50  # samples per channel per read (50 ms at 1 kHz)
    # Measured per-cell scale of the reference plate, N per volt.
    scale_n_per_v: list[float] = field(default_factory=lambda: [4.019e4, 4.137e4, 4.080e4, 4.049e4])


@dataclass
class EmulatorConfig:
    rate_hz: float = 80.0  # HX711 with RATE high; the protocol allows 10..1000
    noise_n: float = 0.1  # per-cell jitter (1 sigma), like the real cells
    # HX711 model: counts = offset + counts_per_n * force, clipped to 24 bits.
    offsets: list[int] = field(default_factory=lambda: [8_300, -12_100, 5_400, -2_700])
    counts_per_n: list[float] = field(default_factory=lambda: [2_180.0, 2_240.0, 2_205.0, 2_195.0])
    diag_period_s: float = 1.0
    seed: int = 0


@dataclass
class ReplayConfig:
    speed: float = 1.0  # 1 = real time; 0 = as fast as possible
    rate_hz: float = 1000.0  # rate of the reference traces


@dataclass
class AcquisitionConfig:
    source: Literal["serial", "nidaq", "emulator", "replay"] = "emulator"
    serial: SerialConfig = field(default_factory=SerialConfig)
    nidaq: NidaqConfig = field(default_factory=NidaqConfig)
    emulator: EmulatorConfig = field(default_factory=EmulatorConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)


@dataclass
class SignalConfig:
    """Reference processing: 2 s tare, 20 ms moving average, +-0.5 N dead-band, floor 1 N."""

    tare_s: float = 2.0
    moving_average_s: float = 0.020  # a time window, so 80 Hz and 1 kHz behave the same
    dead_band_n: float = 0.5
    floor_n: float = 1.0
    calibration_weights_kg: list[float] = field(default_factory=lambda: [0.5, 1.0, 1.5])
    gravity_m_s2: float = 9.80665
    dfdt_window_s: float = 0.050


# --------------------------------------------------------------------------- learning, audio, face


@dataclass
class LearningConfig:
    agent: Literal["paper", "interactive", "thompson", "random"] = "interactive"
    action_space: Literal["discrete", "continuous"] = "discrete"
    amplitudes: list[float] = field(default_factory=lambda: [1.0, 1 / 3, 1 / 9, 1 / 27])
    pitches: list[float] = field(default_factory=lambda: [0.7, 0.9, 1.1, 1.3])
    observation: Literal["target", "trigger_force", "both"] = "target"
    reward_agree: float = 1.0
    reward_disagree: float = 0.0
    reward_no_answer: float = 0.5
    stop_window: int = 10
    stop_min_agree: int = 8
    seed: int = 0


@dataclass
class AudioConfig:
    backend: Literal["sounddevice", "none"] = "sounddevice"
    device: str = ""  # empty: the default output device
    samplerate: int = 48_000
    blocksize: int = 256
    latency: str = "low"  # "low", "high" or seconds as a string
    pitch_mode: Literal["resample", "preserve-duration"] = "resample"
    bank: str = ""  # empty: the default voices shipped in sounds/
    retrigger: Literal["cut", "mix"] = "cut"


@dataclass
class FaceConfig:
    pack: str = ""  # empty: the built-in drawn face
    intensity_per_n: float = 5.0  # PI = 5 x F: 20 N is full pain
    max_intensity: int = 100


# --------------------------------------------------------------------------- session and UI


@dataclass
class SessionConfig:
    voices: list[str] = field(default_factory=lambda: ["male", "female"])
    counterbalance: bool = True  # even participant numbers start with the second voice
    familiarisation_trials: int = 6
    trials_per_voice: int = 120
    block_size: int = 10
    targets_n: list[float] = field(default_factory=lambda: [5.0, 10.0, 15.0, 20.0])
    tracks: int = 3
    ready_s: float = 1.0
    palpation_s: float = 5.0
    decision_s: float = 3.0
    break_after_trial: int = 60
    break_s: float = 90.0
    voice_break_s: float = 300.0
    repeat_unreached: bool = False
    answer_keys: dict[str, str] = field(default_factory=lambda: {"1": "agree", "0": "disagree"})
    data_dir: str = "robopatient-data"
    seed: int = 0


@dataclass
class UIConfig:
    participant_screen: int = 0
    operator_screen: int = -1  # -1: same screen as the participant window
    rotation_deg: int = 0  # the reference back-projection used -90
    mirror: bool = False
    scale: float = 1.0  # the reference used 2
    fullscreen: bool = True
    display_hz: float = 60.0


@dataclass
class Config:
    plate: PlateConfig = field(default_factory=PlateConfig)
    acquisition: AcquisitionConfig = field(default_factory=AcquisitionConfig)
    signal: SignalConfig = field(default_factory=SignalConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    audio: AudioConfig = field(default_factory=AudioConfig)
    face: FaceConfig = field(default_factory=FaceConfig)
    session: SessionConfig = field(default_factory=SessionConfig)
    ui: UIConfig = field(default_factory=UIConfig)


# --------------------------------------------------------------------------- loading and validation


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (list, dict):
        return str(tp).replace("typing.", "")
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any, key: str) -> Any:
    """Check `value` against the annotation `tp`; return it (ints accepted for floats)."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a table, got {type(value).__name__}")
        return _build(tp, value, key)
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise ConfigError(f"{key}: {value!r} is not allowed; expected {_describe(tp)}")
        return value
    if origin is list:
        (item_tp,) = typing.get_args(tp)
        if not isinstance(value, list):
            raise ConfigError(f"{key}: expected a list ({_describe(tp)}), got {value!r}")
        return [_coerce(v, item_tp, f"{key}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        k_tp, v_tp = typing.get_args(tp)
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a table ({_describe(tp)}), got {value!r}")
        return {_coerce(k, k_tp, key): _coerce(v, v_tp, f"{key}.{k}") for k, v in value.items()}
    if origin in (typing.Union, types.UnionType):
        for option in typing.get_args(tp):
            try:
                return _coerce(value, option, key)
            except ConfigError:
                pass
        raise ConfigError(f"{key}: {value!r} does not match {tp}")
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if tp is type(None) and value is None:
        return None
    if isinstance(tp, type) and isinstance(value, tp) and not (tp is int and isinstance(value, bool)):
        return value
    raise ConfigError(f"{key}: expected {_describe(tp)}, got {value!r}")


def _build(cls: type, values: dict[str, Any], prefix: str = "") -> Any:
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for key, value in values.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in names:
            raise ConfigError(f"{full}: unknown key; allowed keys: {', '.join(names)}")
        kwargs[key] = _coerce(value, hints[key], full)
    return cls(**kwargs)


def config_from_dict(values: dict[str, Any]) -> Config:
    return _build(Config, values)


def load_config(path: str | Path | None = None) -> Config:
    """The defaults, overridden by the TOML file at `path` if given."""
    if path is None:
        return Config()
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror or exc}") from exc
    try:
        values = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    try:
        return config_from_dict(values)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def config_to_dict(config: Any) -> dict[str, Any]:
    """Plain data (for session.json and for writing TOML back)."""
    return dataclasses.asdict(config)
