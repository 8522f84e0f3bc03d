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


def setting(default: Any = dataclasses.MISSING, *, help: str, min: float | None = None,
            max: float | None = None, min_exclusive: bool = False, unit: str = "",
            default_factory: Any = dataclasses.MISSING) -> Any:
    """A configuration field that describes itself: its meaning and allowed range.

    The loader checks every number (and every number in a list) against `min`/`max` once, and
    refuses NaN and infinity everywhere; `robopatient config --show` prints `help` and the range.
    """
    meta = {"help": help, "min": min, "max": max, "min_exclusive": min_exclusive, "unit": unit}
    if default_factory is not dataclasses.MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def _check_number(value: Any, meta: Any, key: str) -> None:
    """Refuse non-finite numbers, and numbers outside the field's declared range."""
    if isinstance(value, list):
        for i, v in enumerate(value):
            _check_number(v, meta, f"{key}[{i}]")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    if value != value or value in (float("inf"), float("-inf")):
        raise ConfigError(f"{key}: {value!r} is not a finite number")
    lo, hi = meta.get("min"), meta.get("max")
    too_low = lo is not None and (value <= lo if meta.get("min_exclusive") else value < lo)
    if too_low or (hi is not None and value > hi):
        raise ConfigError(f"{key}: {value!r} is out of range; allowed {_range_text(meta)}")


def _range_text(meta: Any) -> str:
    lo, hi = meta.get("min"), meta.get("max")
    left = "" if lo is None else (f"> {lo}" if meta.get("min_exclusive") else f">= {lo}")
    right = "" if hi is None else f"<= {hi}"
    return " and ".join(t for t in (left, right) if t) or "any finite number"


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
    # Reads closer together than this are batched: at 80 Hz (12.5 ms) it never delays a
    # frame; at 1 kHz it bounds the wake-ups (CPU) at the cost of at most this much latency.
    min_read_interval_s: float = 0.004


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
    rate_hz: float = setting(80.0, help="sample rate of the emulated board (HX711 with RATE high)",
                             min=10.0, max=1000.0, unit="Hz")  # the protocol's range
    noise_n: float = setting(0.1, help="per-cell jitter (1 sigma), like the real cells", min=0.0,
                             unit="N")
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
    moving_average_s: float = setting(
        0.020, help="per-cell moving average, a time window so 80 Hz and 1 kHz behave the same",
        min=0.0, max=1.0, unit="s")
    dead_band_n: float = setting(0.5, help="per-cell |F| below this is set to 0", min=0.0, max=50.0,
                                 unit="N")
    floor_n: float = 1.0
    calibration_weights_kg: list[float] = field(default_factory=lambda: [0.5, 1.0, 1.5])
    gravity_m_s2: float = 9.80665
    dfdt_window_s: float = 0.050


# --------------------------------------------------------------------------- learning, audio, face


@dataclass
class PPOConfig:
    """Hyper-parameters of one PPO preset; the defaults are the study's (preset `paper`)."""

    policy: Literal["joint", "factored"] = "joint"  # factored: amplitude head x pitch head
    hidden: list[int] = field(default_factory=lambda: [64, 64])  # actor and critic alike
    activation: Literal["tanh", "relu"] = "tanh"
    init: Literal["default", "orthogonal"] = "default"  # default: torch's nn.Linear init
    policy_init_gain: float = 0.01  # orthogonal init of the policy output layer (~uniform start)
    lr: float = 3e-4
    critic_lr: float = 0.0  # 0: same as lr
    # Learning-rate factor of the actor's force-dependent weights (all but its output bias, which
    # every force shares): < 1 lets what is learned at one force carry over to the others.
    force_lr_scale: float = 1.0
    adam_betas: list[float] = field(default_factory=lambda: [0.9, 0.999])
    clip: float = 0.2
    epochs: int = 10
    minibatch: int = 64
    update_every: int = 64  # new transitions between updates
    window: int = 0  # 0: learn from the transitions since the last update, then drop them;
    # N > 0: learn from the last N transitions (a sliding window), kept across updates
    ratio_reference: Literal["behaviour", "previous"] = "behaviour"  # see learning/README.md
    entropy_start: float = 0.01
    entropy_end: float = 0.01
    entropy_decay_trials: int = 0  # linear from start to end over this many learned trials
    value_coef: float = 0.5
    normalize_advantage: bool = False
    max_grad_norm: float = 0.5  # 0: no clipping
    log_std_init: float = -0.5  # continuous actions: initial log std (normalised action units)
    prior_logit_scale: float = setting(
        0.0, help="with a population prior: the policy starts from logits this x each sound's worst "
        "normalised value over earlier participants (0, measured best: only the critic starts from "
        "the prior; learning/README.md)", min=0.0, max=100.0)


@dataclass
class InteractivePPOConfig(PPOConfig):
    """Preset `interactive`: PPO for ~120 noisy answers. Chosen by measuring with
    `robopatient bench learn`; why each value: host/robopatient/learning/README.md.
    (Its own class so that a TOML [learning.interactive] table overrides these defaults.)"""

    policy: Literal["joint", "factored"] = "factored"
    hidden: list[int] = field(default_factory=list)  # linear: shared biases + force slopes
    init: Literal["default", "orthogonal"] = "orthogonal"
    lr: float = 0.03
    force_lr_scale: float = 0.3
    adam_betas: list[float] = field(default_factory=lambda: [0.5, 0.999])
    epochs: int = 4
    update_every: int = 1
    window: int = 16
    ratio_reference: Literal["behaviour", "previous"] = "previous"
    entropy_start: float = 0.15
    entropy_end: float = 0.0
    entropy_decay_trials: int = 60


@dataclass
class LearningConfig:
    agent: Literal["paper", "interactive", "thompson", "random"] = "interactive"
    action_space: Literal["discrete", "continuous"] = "discrete"
    amplitudes: list[float] = field(default_factory=lambda: [1.0, 1 / 3, 1 / 9, 1 / 27])
    pitches: list[float] = field(default_factory=lambda: [0.7, 0.9, 1.1, 1.3])
    # Continuous option: a box of pitch factors and amplitude in dB (1/27 = -28.6 dB).
    pitch_range: list[float] = field(default_factory=lambda: [0.7, 1.3])
    amplitude_db_range: list[float] = field(default_factory=lambda: [-28.63, 0.0])
    observation: Literal["target", "trigger_force", "both"] = "target"
    # Forces are normalised as (F - centre) / scale: 5..20 N -> -1..1.
    force_centre_n: float = 12.5
    force_scale_n: float = 7.5
    reward_agree: float = 1.0
    reward_disagree: float = 0.0
    reward_no_answer: float = 0.5
    stop_window: int = 10
    stop_min_agree: int = 8
    thompson_prior: list[float] = field(default_factory=lambda: [1.0, 1.0])  # Beta(a, b)
    thompson_prior_strength: float = setting(
        0.0, help="with a population prior: pseudo-answers per sound added to Thompson's Beta, split "
        "as the population's P(Agree) (0, measured best: none; learning/README.md)", min=0.0, max=1000.0)
    prior: str = setting("", help="population prior file (robopatient.prior/1, written by "
                         "`robopatient learn prior`) the agents start from; empty: none")
    torch_threads: int = 1  # tiny nets run fastest on one thread; 0 leaves torch's default
    paper: PPOConfig = field(default_factory=PPOConfig)
    interactive: InteractivePPOConfig = field(default_factory=InteractivePPOConfig)
    seed: int = 0


@dataclass
class AudioConfig:
    """Pain-sound output (robopatient.audio). The variant grid repeats the study's action values."""

    backend: Literal["sounddevice", "none"] = "sounddevice"  # "none": silent, keeps timing
    device: str = ""  # empty: the default output device; else an index or part of the name
    samplerate: int = 48_000
    blocksize: int = 256  # frames per callback; 0 lets the host API choose
    channels: int = 2  # the mono mix is copied to every channel
    latency: str = "low"  # "low", "high" or seconds as a string, e.g. "0.01"
    pitch_mode: Literal["resample", "preserve-duration", "preserve-formants"] = "resample"  # resample = the study
    bank: str = ""  # empty: the default voices shipped in sounds/
    retrigger: Literal["cut", "mix"] = "cut"  # a trigger while a voice plays: fade it out, or overlay
    fade_ms: float = 5.0  # fade-out of a cut voice (no click)
    amplitudes: list[float] = field(default_factory=lambda: [1.0, 1 / 3, 1 / 9, 1 / 27])
    pitches: list[float] = field(default_factory=lambda: [0.7, 0.9, 1.1, 1.3])
    continuous_slots: int = 8  # variants rendered on demand for the continuous action space


@dataclass
class FaceConfig:
    """The pain face (robopatient.face): a pack of frames, or the built-in drawn face."""

    pack: str = ""  # empty: the built-in drawn face; else a folder of frames 0..N.png per identity
    # voice -> identity sub-folder of the pack; empty: a sub-folder named like the voice or ending
    # in "_<voice>" (the reference layout white_male/, white_female/), else the pack folder itself
    identities: dict[str, str] = field(default_factory=dict)
    crop: list[int] = field(default_factory=list)  # [x, y, width, height] in frame pixels; empty: none
    rotation_deg: float = 0.0  # applied to every frame of the pack after the crop
    scale: float = 1.0  # applied after the rotation
    intensity_per_n: float = 5.0  # PI = 5 x F: 20 N is full pain
    max_intensity: int = 100
    smoothing_s: float = 0.05  # time constant of the displayed intensity following the force
    drawn_style: Literal["auto", "male", "female"] = "auto"  # auto: follows the voice


# --------------------------------------------------------------------------- session and UI


@dataclass
class AutopilotConfig:
    """The simulated participant of `session run --autopilot` (robopatient.session.autopilot).

    Press defaults are from the study's main-trial traces (S4-S8, every third trial): force
    rises ~1.0 s into the window (median; quartiles 0.73-1.25 s), peaks ~0.7 s later at a median
    41 N (10-90 %: 21-68 N) whatever the target - far past it - and 16 of 1200 presses never
    reached the target. Times and forces are log-normal around the medians.
    """

    onset_median_s: float = 0.95
    onset_log_sd: float = 0.35
    rise_median_s: float = 0.7
    rise_log_sd: float = 0.3
    hold_s: float = 0.25
    release_s: float = 0.8
    peak_median_n: float = 41.0
    peak_log_sd: float = 0.4
    p_short: float = 0.013  # the press stops below the target
    cop_sd_mm: float = 20.0  # where the hand presses, around the plate centre
    answer_median_s: float = 0.8  # key press after the decision window opens
    answer_log_sd: float = 0.35


@dataclass
class SessionConfig:
    """The study protocol (robopatient.session); defaults are the reference study's."""

    voices: list[str] = field(default_factory=lambda: ["male", "female"])
    counterbalance: bool = True  # even participant numbers start with the second voice
    familiarisation_trials: int = 6  # per voice, before the main trials; they do not train
    # The study's practice trials played the recorded sound (amplitude 1, pitch 1).
    familiarisation_amplitude: float = 1.0
    familiarisation_pitch: float = 1.0
    familiarisation_intro_s: float = 3.0  # "practice" prompt before each voice's practice trials
    trials_per_voice: int = 120
    block_size: int = 10  # target and track constant within a block
    targets_n: list[float] = field(default_factory=lambda: [5.0, 10.0, 15.0, 20.0])
    tracks: int = 3
    tare_at_start: bool = True  # no-load tare (signal.tare_s) when a session starts or resumes
    ready_s: float = 1.0
    palpation_s: float = 5.0
    decision_s: float = 3.0
    break_after_trial: int = 60  # main trial of each voice after which to break; 0: no break
    break_s: float = 90.0
    voice_break_s: float = 300.0
    repeat_unreached: bool = False  # repeat a trial whose force never reached the target
    answer_keys: dict[str, str] = field(default_factory=lambda: {"1": "agree", "0": "disagree"})
    onset_timeout_s: float = 1.0  # how long to wait for the audio path to report a sound onset
    virtual_step_s: float = 0.25  # --fast: virtual-clock step (crossings still found per frame)
    data_dir: str = "robopatient-data"
    seed: int = 0
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)


@dataclass
class KioskConfig:
    """`robopatient kiosk`: the mode it opens in, and the teaching screens (robopatient.ui)."""

    mode: Literal["study", "teach"] = setting("study", help="the mode the kiosk opens in: the study protocol "
                                              "or the teaching kiosk (--mode overrides it)")
    idle_return_s: float = setting(60.0, help="teaching: back to the start screen after this long without "
                                   "force or touch", min=5.0, max=3600.0, unit="s")
    activity_force_n: float = setting(2.0, help="teaching: force above this counts as the trainee being there",
                                      min=0.0, max=50.0, unit="N")
    demo_press_max_n: float = setting(55.0, help="teaching demo: the force a press held on the map approaches",
                                      min=1.0, max=200.0, unit="N")
    demo_press_rise_s: float = setting(2.0, help="teaching demo: time constant of that approach (harder the "
                                       "longer it is held)", min=0.05, max=20.0, unit="s")


@dataclass
class UIConfig:
    """The kiosk windows (robopatient.ui)."""

    participant_screen: int = 0
    operator_screen: int = -1  # -1: same screen as the participant window
    rotation_deg: Literal[0, 90, 180, 270, -90, -180, -270] = 0  # the reference back-projection used -90
    mirror: bool = False  # horizontal flip, for a projector behind a screen
    scale: float = 1.0  # the reference used 2; content is scaled about the window centre
    fullscreen: bool = True
    display_hz: float = 60.0
    bar_full_scale_n: float = 0.0  # 0: the largest session target (20 N)
    show_touch_buttons: bool = True  # on-screen Agree / Disagree during the decision window
    hide_cursor: bool = True  # over the participant window
    plot_window_s: float = 10.0  # operator live plot history
    # Operator shortcuts: a modifier chord, so a participant cannot hit them by accident.
    shortcut_pause: str = "Ctrl+Shift+P"
    shortcut_resume: str = "Ctrl+Shift+R"
    shortcut_abort: str = "Ctrl+Shift+A"
    shortcut_quit: str = "Ctrl+Shift+Q"
    shortcut_operator: str = "Ctrl+Shift+O"  # show / raise the operator window
    demo_press_key: str = "Space"  # demo: hold to press the emulated plate (or hold the mouse)
    calibration_capture_s: float = 2.0  # averaging time of each calibration reading
    calibration_min_r2: float = 0.98  # a cell fit below this is refused (weight missing / misplaced)
    # `robopatient kiosk --demo`: every phase of the study, shortened for a visitor (--full: the study's).
    demo_familiarisation_trials: int = 2
    demo_trials_per_voice: int = 6
    demo_block_size: int = 2
    demo_break_after_trial: int = 3
    demo_break_s: float = 10.0
    demo_voice_break_s: float = 15.0


# --------------------------------------------------------------------------- teaching


@dataclass
class AbdomenConfig:
    """Where the phantom lies on the plate and how it is oriented (robopatient.teaching.abdomen).

    Plate coordinates are those of `plate.cell_positions_mm` (mm from the plate centre)."""

    centre_mm: list[float] = setting(default_factory=lambda: [0.0, 0.0], help="phantom centre on the plate (x, y)",
                                     min=-500.0, max=500.0, unit="mm")
    width_mm: float = setting(200.0, help="phantom size across the body (patient's right to left)", min=10.0,
                              max=1000.0, unit="mm")
    length_mm: float = setting(200.0, help="phantom size along the body (head to feet)", min=10.0, max=1000.0,
                               unit="mm")
    head_edge: Literal["+y", "-y", "+x", "-x"] = setting("+y", help="plate edge toward the patient's head")
    # Supine, head at +y, seen from above: the patient's right is at -x.
    patient_right: Literal["+y", "-y", "+x", "-x"] = setting("-x", help="plate edge on the patient's right")
    column_edges: list[float] = setting(default_factory=lambda: [1 / 3, 2 / 3], min=0.0, max=1.0,
                                        help="the two mid-clavicular lines, as fractions from the patient's right")
    row_edges: list[float] = setting(default_factory=lambda: [1 / 3, 2 / 3], min=0.0, max=1.0,
                                     help="subcostal and intertubercular lines, as fractions from the head")
    umbilicus: list[float] = setting(default_factory=lambda: [0.5, 0.5], min=0.0, max=1.0,
                                     help="umbilicus (quadrant centre) as fractions (across, along)")


@dataclass
class TeachingConfig:
    """The teaching mode (robopatient.teaching): force bands, pain levels, debrief score."""

    abdomen: AbdomenConfig = field(default_factory=AbdomenConfig)
    case: str = setting("appendicitis", help="default case: a shipped case name or a case file")
    mode: Literal["practice", "assessment"] = setting("practice", help="assessment: the case is hidden")
    voice: str = setting("female", help="voice of the patient (a voice of the sound bank)")
    profiles: dict[str, str] = setting(default_factory=dict,
                                       help="voice -> voice profile file; a voice not listed uses the preset")
    data_dir: str = setting("robopatient-exams", help="folder of exam folders")
    tare_at_start: bool = setting(True, help="no-load tare (signal.tare_s) before each exam (board sources)")
    touch_min_n: float = setting(3.0, help="below this the hand is not examining (centre of pressure unreliable)",
                                 min=0.0, max=50.0, unit="N")
    light_max_n: float = setting(15.0, help="light (superficial) palpation: touch_min_n up to this", min=1.0,
                                 max=100.0, unit="N")
    deep_min_n: float = setting(20.0, help="deep palpation: at least this", min=1.0, max=150.0, unit="N")
    safe_limit_n: float = setting(45.0, help="more force than a trainee should use", min=1.0, max=200.0, unit="N")
    dwell_s: float = setting(0.3, help="time in a force band over a region for it to count as examined",
                             min=0.0, max=10.0, unit="s")
    levels: list[float] = setting(default_factory=lambda: [20.0, 45.0, 70.0], min=0.0, max=100.0,
                                  help="pain at which the mild, moderate and severe sounds play")
    rearm_drop: float = setting(10.0, help="a level sounds again only after pain fell this far below it",
                                min=0.0, max=100.0)
    refractory_s: float = setting(1.0, help="least time between two level sounds", min=0.0, max=30.0, unit="s")
    score_light: float = setting(0.2, help="score weight: fraction of regions palpated lightly", min=0.0)
    score_deep: float = setting(0.2, help="score weight: fraction of regions palpated deeply", min=0.0)
    score_order: float = setting(0.2, help="score weight: the tender area examined last", min=0.0)
    score_force: float = setting(0.2, help="score weight: force within the safe limit", min=0.0)
    score_answer: float = setting(0.2, help="score weight: the tender region named", min=0.0)
    excess_zero_s: float = setting(2.0, help="time above the safe limit at which the force score reaches 0",
                                   min=0.0, min_exclusive=True, max=600.0, unit="s")
    max_duration_s: float = setting(600.0, help="an exam still examining after this ends (kiosk left alone)",
                                    min=1.0, max=7200.0, unit="s")
    debrief_points: int = setting(400, help="points of the debrief's path and force curves", min=10, max=100_000)
    virtual_step_s: float = setting(0.05, help="--fast: virtual-clock step", min=0.001, max=1.0, unit="s")
    seed: int = setting(0, help="seed of the random trainee")


# --------------------------------------------------------------------------- analysis


@dataclass
class AnalysisConfig:
    """`robopatient analyze`: windows and data-quality thresholds (floor: signal.floor_n)."""

    window_trials: int = 24  # compare the first and the last N main trials of each voice
    rest_window_s: float = 0.1  # resting level = median force over the trace's first 100 ms
    floor_tolerance_n: float = 0.5  # "at the floor" = within this of signal.floor_n (the dead-band)
    mostly_missing_fraction: float = 0.5  # warn when more answers than this are missing
    short_trace_fraction: float = 0.95  # warn below this fraction of the session's median length
    alpha: float = 0.05  # significance level used in the report's sentences


# --------------------------------------------------------------------------- selftest


@dataclass
class SelftestConfig:
    """`robopatient selftest`: how long each check runs and what counts as a pass."""

    source_s: float = 2.5  # board check: long enough for two DIAG reports (1 s period)
    rate_tolerance: float = 0.05  # measured sample rate within 5 % of the configured one
    audio_latency_max_ms: float = 50.0  # cue trigger to first sample at the DAC
    audio_timeout_s: float = 2.0  # a stream that has not called back by then is not running
    display_timeout_s: float = 30.0  # Qt start-up in a child process (slow first start from a bundle)
    # A 1 kHz session (252 trials, traces as text) takes ~200 MB; leave room for several.
    min_free_mb: float = 1000.0
    session_trials: int = 5  # autopilot trials run headless on a virtual clock
    session_timeout_s: float = 120.0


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
    kiosk: KioskConfig = field(default_factory=KioskConfig)
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)
    teaching: TeachingConfig = field(default_factory=TeachingConfig)
    selftest: SelftestConfig = field(default_factory=SelftestConfig)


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
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in values.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in fields:
            raise ConfigError(f"{full}: unknown key; allowed keys: {', '.join(fields)}")
        kwargs[key] = _coerce(value, hints[key], full)
        _check_number(kwargs[key], fields[key].metadata, full)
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
