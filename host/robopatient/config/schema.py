"""The settings: one frozen dataclass per section, the reference study's numbers as defaults,
and the rules that relate several keys.

Every field is declared with `setting(default, help=..., min=..., max=..., unit=...)` (fields.py):
its meaning and allowed range sit next to it, and `robopatient config --show` prints them. A rule
that relates keys lives with the section that holds them, as its `relations()` method: it yields a
`Broken(keys, why)` for each combination that cannot work, and the loader (loader.py) refuses the
file naming those keys, so `robopatient config --config FILE` refuses what any command would.
Each package owns its section (exported by robopatient.config, __init__.py); nothing else defines
configuration. Sections are frozen: code that needs another value builds a changed copy
(`dataclasses.replace`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

from robopatient.config.fields import Broken, section, setting

AudioBackend = Literal["sounddevice", "none"]
AgentName = Literal["paper", "interactive", "thompson", "bayes", "random"]
SIGNED_24 = (-(1 << 23), (1 << 23) - 1)
PITCH_MIN, PITCH_MAX = 0.25, 4.0  # a pitch factor outside this is no longer a voice


# --------------------------------------------------------------------------- plate and acquisition


@dataclass(frozen=True)
class PlateConfig:
    """Geometry of the force plate (reference: 250 x 250 mm acrylic, cells 246 mm apart)."""

    cell_positions_mm: list[list[float]] = setting(
        help="cell positions [x, y] from the plate centre in channel order 1..4: front-left, front-right, "
             "back-right, back-left (hardware/README.md)", min=-1000.0, max=1000.0, unit="mm", length=4,
        default_factory=lambda: [[-123.0, -123.0], [123.0, -123.0], [123.0, 123.0], [-123.0, 123.0]])
    plate_size_mm: float = setting(250.0, help="side of the square plate", min=10.0, max=2000.0, unit="mm")
    cell_capacity_kg: float = setting(20.0, help="rated load of one cell", min=0.0, min_exclusive=True,
                                      max=10_000.0, unit="kg")


@dataclass(frozen=True)
class SerialConfig:
    """The board on a USB serial port (robopatient.sources.serial_source)."""

    port: str = setting("", help="serial port of the board; empty: find it by USB id or by its INFO reply")
    baudrate: int = setting(500_000, help="UART speed, as the firmware sets it", min=1200, max=4_000_000,
                            unit="baud")
    usb_ids: list[list[int]] = setting(
        help="USB [vid, pid] pairs searched for the board: CH340, FTDI FT232R, ATmega16U2 (Uno)",
        min=0, max=0xFFFF,
        default_factory=lambda: [[0x1A86, 0x7523], [0x0403, 0x6001], [0x2341, 0x0043], [0x2341, 0x0001]])
    reconnect_initial_s: float = setting(0.1, help="first wait before reconnecting a lost board (doubles)",
                                         min=0.0, min_exclusive=True, max=60.0, unit="s")
    reconnect_max_s: float = setting(2.0, help="longest wait between reconnection attempts", min=0.0,
                                     min_exclusive=True, max=600.0, unit="s")
    read_timeout_s: float = setting(0.05, help="timeout of one serial read", min=0.0, min_exclusive=True,
                                    max=10.0, unit="s")
    # At 80 Hz (12.5 ms) it never delays a frame; at 1 kHz it bounds the wake-ups (CPU).
    min_read_interval_s: float = setting(0.004, help="reads closer together than this are batched "
                                         "(at most this much added latency)", min=0.0, max=1.0, unit="s")


@dataclass(frozen=True)
class NidaqConfig:
    """The original lab set-up: NI USB-6212, ai1..ai4, +-0.2 V, 1 kHz."""

    device: str = setting("Dev1", help="NI-DAQmx device name")
    channels: list[str] = setting(help="analog input channels, one per cell in channel order", length=4,
                                  unique=True, default_factory=lambda: ["ai1", "ai2", "ai3", "ai4"])
    range_v: float = setting(0.2, help="input range +-range_v", min=0.0, min_exclusive=True, max=10.0,
                             unit="V")
    rate_hz: float = setting(1000.0, help="sample rate per channel", min=1.0, max=100_000.0, unit="Hz")
    read_block: int = setting(50, help="samples per channel per read (50 ms at 1 kHz)", min=1,
                              max=100_000)
    scale_n_per_v: list[float] = setting(help="measured per-cell scale of the reference plate", unit="N/V", length=4,
                                         default_factory=lambda: [4.019e4, 4.137e4, 4.080e4, 4.049e4])


@dataclass(frozen=True)
class EmulatorConfig:
    """The built-in board emulator (robopatient.sources.emulator)."""

    rate_hz: float = setting(80.0, help="sample rate of the emulated board (HX711 with RATE high)",
                             min=10.0, max=1000.0, unit="Hz")  # the protocol's range
    noise_n: float = setting(0.1, help="per-cell jitter (1 sigma), like the real cells", min=0.0,
                             unit="N")
    offsets: list[int] = setting(help="HX711 model: zero-load counts per cell (counts = offset + "
                                 "counts_per_n * force, clipped to 24 bits)", min=SIGNED_24[0],
                                 max=SIGNED_24[1], length=4, default_factory=lambda: [8_300, -12_100, 5_400, -2_700])
    counts_per_n: list[float] = setting(help="HX711 model: counts per newton per cell", min=0.0,
                                        min_exclusive=True, max=1e6, length=4,
                                        default_factory=lambda: [2_180.0, 2_240.0, 2_205.0, 2_195.0])
    diag_period_s: float = setting(1.0, help="period of the emulated DIAG reports", min=0.0,
                                   min_exclusive=True, max=60.0, unit="s")
    seed: int = setting(0, help="seed of the emulated noise", min=0)


@dataclass(frozen=True)
class ReplayConfig:
    """Replay of recorded reference traces (robopatient.sources.replay)."""

    speed: float = setting(1.0, help="playback speed: 1 = real time; 0 = as fast as possible", min=0.0,
                           max=1000.0)
    rate_hz: float = setting(1000.0, help="sample rate of the reference traces", min=1.0, max=100_000.0,
                             unit="Hz")


@dataclass(frozen=True)
class AcquisitionConfig:
    """Where the force comes from, and each source's settings."""

    source: Literal["serial", "nidaq", "emulator", "replay"] = setting(
        "emulator", help="force source: the board, the NI DAQ, the emulator, or a recorded trace")
    serial: SerialConfig = section(SerialConfig)
    nidaq: NidaqConfig = section(NidaqConfig)
    emulator: EmulatorConfig = section(EmulatorConfig)
    replay: ReplayConfig = section(ReplayConfig)


@dataclass(frozen=True)
class SignalConfig:
    """Reference processing: 2 s tare, 20 ms moving average, +-0.5 N dead-band, floor 1 N."""

    tare_s: float = setting(2.0, help="no-load averaging time of a tare", min=0.0, max=60.0, unit="s")
    moving_average_s: float = setting(
        0.020, help="per-cell moving average, a time window so 80 Hz and 1 kHz behave the same",
        min=0.0, max=1.0, unit="s")
    dead_band_n: float = setting(0.5, help="per-cell |F| below this is set to 0", min=0.0, max=50.0,
                                 unit="N")
    floor_n: float = setting(1.0, help="the total force is floored at this", min=0.0, max=50.0, unit="N")
    calibration_weights_kg: list[float] = setting(
        help="known weights of a calibration, in order", min=0.0, min_exclusive=True, max=100.0, unit="kg",
        min_length=2, default_factory=lambda: [0.5, 1.0, 1.5])
    gravity_m_s2: float = setting(9.80665, help="local gravity (weights to newtons)", min=9.7, max=9.9,
                                  unit="m/s^2")
    dfdt_window_s: float = setting(0.050, help="window of the force's rate of change dF/dt", min=0.0,
                                   min_exclusive=True, max=1.0, unit="s")


# --------------------------------------------------------------------------- learning, audio, face

@dataclass(frozen=True)
class PPOConfig:
    """Hyper-parameters of one PPO preset; the defaults are the study's (preset `paper`)."""

    policy: Literal["joint", "factored"] = setting("joint", help="joint: one head over the grid; "
                                                   "factored: amplitude head x pitch head")
    hidden: list[int] = setting(help="hidden layer sizes of actor and critic alike; empty: linear",
                                min=1, max=4096, default_factory=lambda: [64, 64])
    activation: Literal["tanh", "relu"] = setting("tanh", help="hidden-layer activation")
    init: Literal["default", "orthogonal"] = setting("default", help="weight init (default: torch's nn.Linear)")
    policy_init_gain: float = setting(0.01, help="orthogonal init gain of the policy output layer "
                                      "(small: a near-uniform start)", min=0.0, max=10.0)
    lr: float = setting(3e-4, help="Adam learning rate", min=0.0, min_exclusive=True, max=1.0)
    critic_lr: float = setting(0.0, help="critic learning rate; 0: same as lr", min=0.0, max=1.0)
    force_lr_scale: float = setting(1.0, help="learning-rate factor of the actor's force-dependent "
                                    "weights (< 1 carries what one force learns to the others)", min=0.0, max=10.0)
    adam_betas: list[float] = setting(help="Adam (beta1, beta2)", min=0.0, max=1.0, max_exclusive=True,
                                      length=2, default_factory=lambda: [0.9, 0.999])
    clip: float = setting(0.2, help="PPO clip range of the probability ratio", min=0.0, min_exclusive=True, max=1.0,
                          max_exclusive=True)
    epochs: int = setting(10, help="passes over the batch per update", min=1, max=1000)
    minibatch: int = setting(64, help="minibatch size", min=1, max=100_000)
    update_every: int = setting(64, help="new transitions between updates", min=1, max=100_000)
    window: int = setting(0, help="0: learn from the transitions since the last update, then drop them; "
                          "N: learn from the last N (a sliding window; N >= update_every)", min=0, max=100_000)
    ratio_reference: Literal["behaviour", "previous"] = setting(
        "behaviour", help="policy the ratio is taken against (learning/README.md)")
    entropy_start: float = setting(0.01, help="entropy bonus at the first learned trial", min=0.0, max=10.0)
    entropy_end: float = setting(0.01, help="entropy bonus after entropy_decay_trials", min=0.0, max=10.0)
    entropy_decay_trials: int = setting(0, help="learned trials of the linear decay from start to end",
                                        min=0, max=100_000)
    value_coef: float = setting(0.5, help="weight of the value loss", min=0.0, max=100.0)
    normalize_advantage: bool = setting(False, help="normalise advantages per minibatch")
    max_grad_norm: float = setting(0.5, help="gradient norm clip; 0: no clipping", min=0.0, max=1000.0)
    log_std_init: float = setting(-0.5, help="continuous actions: initial log std (normalised units)",
                                  min=-10.0, max=2.0)
    prior_logit_scale: float = setting(
        0.0, help="with a population prior: the policy starts from logits this x each sound's worst "
        "normalised value over earlier participants (0, measured best: the start leans nowhere; "
        "learning/README.md)", min=0.0, max=100.0)
    prior_shape_gain: float = setting(
        0.0, help="with a population prior (factored policy): each head's logits are learned along the "
        "principal directions of earlier participants' preferences, each at this x the square root of "
        "its share of their variation (at least 1) times the learning rate; 0: off (learning/README.md)",
        min=0.0, max=100.0)
    prior_lr: float = setting(0.0, help="with a population prior: the learning rate (actor and critic) "
                              "in place of lr; 0: lr", min=0.0, max=1.0)

    def relations(self) -> Iterator[Broken]:
        if self.window and self.window < self.update_every:
            yield Broken(("window", "update_every"), f"a window of {self.window} must be 0 or >= update_every "
                         f"({self.update_every}), else transitions are never learned from")


def interactive_preset() -> PPOConfig:
    """Preset `interactive`: PPO for ~120 noisy answers. Chosen by measuring with
    `robopatient bench learn`; why each value: host/robopatient/learning/README.md."""
    return PPOConfig(policy="factored", hidden=[], init="orthogonal", lr=0.03, force_lr_scale=0.3,
                     adam_betas=[0.5, 0.999], epochs=4, update_every=1, window=16,
                     ratio_reference="previous", entropy_start=0.15, entropy_end=0.0,
                     entropy_decay_trials=60, prior_shape_gain=3.0, prior_lr=0.02)


@dataclass(frozen=True)
class BayesConfig:
    """Agent `bayes`: a Bayesian logistic model of P(Agree | force, sound), Laplace posterior, Bayes-UCB."""

    z: float = setting(1.5, help="optimism: a sound's score is its posterior mean logit + z x its posterior "
                       "sd (Bayes-UCB); 0: greedy", min=0.0, max=10.0)
    effect_sd: float = setting(1.0, help="prior sd of the linear amplitude and pitch effects (logit per "
                               "level-coordinate unit)", min=0.0, min_exclusive=True, max=100.0)
    curvature_sd: float = setting(0.25, help="prior sd of the curved effects (quadratic and higher per axis, "
                                  "amplitude x pitch)", min=0.0, max=100.0)
    interaction_sd: float = setting(0.3, help="prior sd of the force x amplitude and force x pitch effects",
                                    min=0.0, max=100.0)
    cover_trials: int = setting(4, help="the first N answers go to sounds whose amplitude and pitch levels "
                                "have been played least (so middle levels are heard early)", min=0, max=10_000)
    level_bonus: float = setting(0.0, help="information bonus (logit) of a sound: this / (1 + answers at its "
                                 "amplitude level) + this / (1 + answers at its pitch level), so rarely "
                                 "heard levels are tried again; 0: off", min=0.0, max=10.0)
    prior_min_sd: float = setting(0.2, help="with a population prior: each effect's prior sd is "
                                  "sqrt(population spread^2 + this^2)", min=0.0, max=100.0)


@dataclass(frozen=True)
class LearningConfig:
    """The agent that learns which sound fits which force (robopatient.learning)."""

    agent: AgentName = setting(
        "interactive", help="the learner: a PPO preset, Thompson sampling, a Bayesian logistic model "
        "(bayes), or random choices")
    action_space: Literal["discrete", "continuous"] = setting(
        "discrete", help="discrete: the amplitude x pitch grid; continuous: a box of them")
    amplitudes: list[float] = setting(help="amplitude levels of the discrete grid", min=0.0, min_exclusive=True,
                                      max=1.0,
                                      min_length=1, default_factory=lambda: [1.0, 1 / 3, 1 / 9, 1 / 27])
    pitches: list[float] = setting(help="pitch factors of the discrete grid (playback rate)", min=PITCH_MIN,
                                   max=PITCH_MAX, min_length=1, default_factory=lambda: [0.7, 0.9, 1.1, 1.3])
    pitch_range: list[float] = setting(help="continuous: [low, high] pitch factor", min=PITCH_MIN,
                                       max=PITCH_MAX, length=2, default_factory=lambda: [0.7, 1.3])
    amplitude_db_range: list[float] = setting(help="continuous: [low, high] amplitude (1/27 = -28.6 dB)",
                                              min=-120.0, max=0.0, unit="dB", length=2,
                                              default_factory=lambda: [-28.63, 0.0])
    observation: Literal["target", "trigger_force", "both"] = setting(
        "target", help="what the agent sees of the trial's force")
    force_centre_n: float = setting(12.5, help="forces are normalised as (F - centre) / scale: 5..20 N -> -1..1",
                                    min=0.0, max=200.0, unit="N")
    force_scale_n: float = setting(7.5, help="see force_centre_n", min=0.0, min_exclusive=True, max=200.0, unit="N")
    reward_agree: float = setting(1.0, help="reward of an Agree answer")
    reward_disagree: float = setting(0.0, help="reward of a Disagree answer")
    reward_no_answer: float = setting(0.5, help="reward when no answer came in the decision window")
    stop_window: int = setting(10, help="stop rule: over the last N trials", min=1, max=10_000)
    stop_min_agree: int = setting(8, help="stop rule: at least this many Agree (<= stop_window)", min=1,
                                  max=10_000)
    thompson_prior: list[float] = setting(help="Thompson sampling prior Beta(a, b)", min=0.0, min_exclusive=True,
                                          max=1e6,
                                          length=2, default_factory=lambda: [1.0, 1.0])
    thompson_prior_strength: float = setting(
        0.0, help="with a population prior: pseudo-answers per sound added to Thompson's Beta, split "
        "as the population's P(Agree) (0, measured best: none; learning/README.md)", min=0.0, max=1000.0)
    prior: str = setting("", help="population prior file (robopatient.prior/1, written by "
                         "`robopatient learn prior`) the agents start from; empty: none")
    torch_threads: int = setting(1, help="torch threads (tiny nets run fastest on one); 0: torch's default",
                                 min=0, max=256)
    paper: PPOConfig = section(PPOConfig, "PPO preset `paper`: the study's hyper-parameters")
    interactive: PPOConfig = section(PPOConfig, "PPO preset `interactive`: tuned for ~120 noisy answers",
                                     interactive_preset)
    bayes: BayesConfig = section(BayesConfig)
    seed: int = setting(0, help="seed of the agents", min=0)

    def relations(self) -> Iterator[Broken]:
        if self.stop_min_agree > self.stop_window:
            yield Broken(("stop_min_agree", "stop_window"), f"{self.stop_min_agree} Agree answers can never "
                         f"come in the last {self.stop_window} trials: stop_min_agree must be <= stop_window")
        for key, box in (("pitch_range", self.pitch_range), ("amplitude_db_range", self.amplitude_db_range)):
            if not box[0] < box[1]:
                yield Broken((key,), f"expected [low, high] with low < high, got {box}")
        if self.agent == "thompson" and self.action_space != "discrete":
            yield Broken(("agent", "action_space"), "agent 'thompson' needs learning.action_space = 'discrete'")
        if self.observation != "target" and self.action_space == "continuous":
            yield Broken(("observation", "action_space"), f"observation {self.observation!r} needs the trigger "
                         "force, but continuous actions must be rendered before the trial: use "
                         "observation = 'target'")
        if self.prior and self.agent == "random":
            yield Broken(("agent", "prior"), "agent 'random' cannot start from a population prior")
        if self.prior and self.action_space != "discrete":
            yield Broken(("prior", "action_space"), "a population prior needs the discrete action space")


@dataclass(frozen=True)
class AudioConfig:
    """Pain-sound output (robopatient.audio). The variant grid repeats the study's action values."""

    backend: AudioBackend = setting("sounddevice", help="sounddevice: PortAudio; "
                                                      "none: silent, keeps timing")
    device: str = setting("", help="output device: an index or part of its name; empty: the default")
    missing: Literal["silent", "refuse"] = setting(
        "silent", help="no sound card (backend sounddevice finds no output): every command runs silent and says "
                       "so (stderr; the kiosk's operator window), or every command refuses to start (exit 2)")
    samplerate: int = setting(48_000, help="output sample rate", min=8000, max=384_000, unit="Hz")
    blocksize: int = setting(256, help="frames per callback; 0 lets the host API choose", min=0, max=16384)
    channels: int = setting(2, help="output channels (the mono mix is copied to each)", min=1, max=64)
    latency: Literal["low", "high"] | float = setting(
        "low", help="output latency: 'low', 'high' or seconds", min=0.0, min_exclusive=True,
        max=2.0, max_exclusive=True,
        unit="s")
    pitch_mode: Literal["resample", "preserve-duration", "preserve-formants"] = setting(
        "resample", help="how pitch changes: resample (the study; duration changes too), keep the duration, "
                         "or keep duration and formants")
    bank: str = setting("", help="folder of voices; empty: the default voices shipped with the package")
    retrigger: Literal["cut", "mix"] = setting("cut", help="a trigger while a voice plays: fade it out, or overlay")
    fade_ms: float = setting(5.0, help="fade-out of a cut voice (no click)", min=0.0, max=1000.0, unit="ms")
    amplitudes: list[float] = setting(help="amplitudes rendered in advance", min=0.0, min_exclusive=True, max=1.0,
                                      min_length=1, default_factory=lambda: [1.0, 1 / 3, 1 / 9, 1 / 27])
    pitches: list[float] = setting(help="pitch factors rendered in advance", min=PITCH_MIN, max=PITCH_MAX,
                                   min_length=1, default_factory=lambda: [0.7, 0.9, 1.1, 1.3])
    continuous_slots: int = setting(8, help="variants rendered on demand for the continuous action space",
                                    min=0, max=1024)


@dataclass(frozen=True)
class FaceConfig:
    """The pain face (robopatient.face): a pack of frames, or the built-in drawn face."""

    pack: str = setting("", help="folder of frames 0..N.png per identity; empty: the built-in drawn face")
    identities: dict[str, str] = setting(
        help="voice -> identity sub-folder of the pack; empty: a sub-folder named like the voice or ending "
             "in _<voice> (white_male/), else the pack folder itself", default_factory=dict)
    crop: list[int] = setting(help="[x, y, width, height] in frame pixels; empty: no crop", min=0,
                              length=(0, 4), default_factory=list)
    rotation_deg: float = setting(0.0, help="rotation of every frame after the crop", min=-360.0, max=360.0,
                                  unit="deg")
    scale: float = setting(1.0, help="scale of every frame after the rotation", min=0.0, min_exclusive=True, max=10.0)
    intensity_per_n: float = setting(5.0, help="pain intensity per newton (5: 20 N is full pain)", min=0.0,
                                     max=1000.0, unit="1/N")
    max_intensity: int = setting(100, help="full pain intensity (the last frame)", min=1, max=10_000)
    smoothing_s: float = setting(0.05, help="time constant of the displayed intensity following the force",
                                 min=0.0, max=10.0, unit="s")
    drawn_style: Literal["auto", "male", "female"] = setting("auto", help="drawn face; auto: follows the voice")


# --------------------------------------------------------------------------- session and UI


@dataclass(frozen=True)
class AutopilotConfig:
    """The simulated participant of `session run --autopilot` (robopatient.session.autopilot).

    Press defaults are from the study's main-trial traces (S4-S8, every third trial): force
    rises ~1.0 s into the window (median; quartiles 0.73-1.25 s), peaks ~0.7 s later at a median
    41 N (10-90 %: 21-68 N) whatever the target - far past it - and 16 of 1200 presses never
    reached the target. Times and forces are log-normal around the medians.
    """

    onset_median_s: float = setting(0.95, help="press onset after the window opens (median)",
                                    min=0.0, min_exclusive=True,
                                    max=60.0, unit="s")
    onset_log_sd: float = setting(0.35, help="log-normal spread of the onset", min=0.0, max=5.0)
    rise_median_s: float = setting(0.7, help="onset to peak (median)", min=0.0, min_exclusive=True, max=60.0, unit="s")
    rise_log_sd: float = setting(0.3, help="log-normal spread of the rise", min=0.0, max=5.0)
    hold_s: float = setting(0.25, help="time held at the peak", min=0.0, max=60.0, unit="s")
    release_s: float = setting(0.8, help="peak to release", min=0.0, max=60.0, unit="s")
    peak_median_n: float = setting(41.0, help="peak force (median)", min=0.0, min_exclusive=True, max=500.0, unit="N")
    peak_log_sd: float = setting(0.4, help="log-normal spread of the peak", min=0.0, max=5.0)
    p_short: float = setting(0.013, help="probability that a press stops below the target", min=0.0, max=1.0)
    cop_sd_mm: float = setting(20.0, help="spread of where the hand presses around the plate centre",
                               min=0.0, max=500.0, unit="mm")
    answer_median_s: float = setting(0.8, help="key press after the decision window opens (median)",
                                     min=0.0, min_exclusive=True, max=60.0, unit="s")
    answer_log_sd: float = setting(0.35, help="log-normal spread of the answer time", min=0.0, max=5.0)


@dataclass(frozen=True)
class SessionConfig:
    """The study protocol (robopatient.session); defaults are the reference study's."""

    voices: list[str] = setting(help="voices of the session", min_length=1, unique=True,
                                default_factory=lambda: ["male", "female"])
    counterbalance: bool = setting(True, help="even participant numbers start with the second voice")
    familiarisation_trials: int = setting(6, help="practice trials per voice; they do not train", min=0,
                                          max=1000)
    familiarisation_amplitude: float = setting(1.0, help="amplitude of the practice sound (the study: "
                                               "the recorded sound)", min=0.0, min_exclusive=True, max=1.0)
    familiarisation_pitch: float = setting(1.0, help="pitch factor of the practice sound", min=PITCH_MIN,
                                           max=PITCH_MAX)
    familiarisation_intro_s: float = setting(3.0, help="'practice' prompt before each voice's practice",
                                             min=0.0, max=600.0, unit="s")
    trials_per_voice: int = setting(120, help="main trials per voice", min=1, max=10_000)
    block_size: int = setting(10, help="trials with the same target and track", min=1, max=10_000)
    targets_n: list[float] = setting(help="target forces; the sound plays when the force reaches the target",
                                     min=0.0, min_exclusive=True, max=500.0, unit="N", min_length=1,
                                     default_factory=lambda: [5.0, 10.0, 15.0, 20.0])
    tracks: int = setting(3, help="pain tracks per voice", min=1, max=100)
    tare_at_start: bool = setting(True, help="no-load tare (signal.tare_s) when a session starts or resumes")
    ready_s: float = setting(1.0, help="'ready' before each palpation", min=0.0, max=600.0, unit="s")
    palpation_s: float = setting(5.0, help="palpation window (the original code: 3 s)", min=0.0, min_exclusive=True,
                                 max=600.0, unit="s")
    decision_s: float = setting(3.0, help="decision window; no answer: reward_no_answer", min=0.0,
                                max=600.0, unit="s")
    break_after_trial: int = setting(60, help="main trial of each voice after which to break; 0: no break",
                                     min=0, max=10_000)
    break_s: float = setting(90.0, help="the mid-voice break", min=0.0, max=3600.0, unit="s")
    voice_break_s: float = setting(300.0, help="the break between voices", min=0.0, max=3600.0, unit="s")
    repeat_unreached: bool = setting(False, help="repeat a trial whose force never reached the target")
    answer_keys: dict[str, Literal["agree", "disagree"]] = setting(
        help="key -> answer", min_length=1, default_factory=lambda: {"1": "agree", "0": "disagree"})
    onset_timeout_s: float = setting(1.0, help="wait for the audio path to report a sound onset", min=0.0,
                                     max=60.0, unit="s")
    virtual_step_s: float = setting(0.25, help="--fast: virtual-clock step (crossings still found per frame)",
                                    min=0.0, min_exclusive=True, max=60.0, unit="s")
    data_dir: str = setting("robopatient-data", help="session folders go here")
    seed: int = setting(0, help="seed of the trial schedule", min=0)
    autopilot: AutopilotConfig = section(AutopilotConfig)


@dataclass(frozen=True)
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


@dataclass(frozen=True)
class UIConfig:
    """The kiosk windows (robopatient.ui)."""

    participant_screen: int = setting(0, help="screen of the participant window (0 = first)", min=0, max=16)
    operator_screen: int = setting(-1, help="screen of the operator window; -1: the participant's", min=-1,
                                   max=16)
    rotation_deg: Literal[0, 90, 180, 270, -90, -180, -270] = setting(
        0, help="rotation of the participant window (the reference back-projection: -90)", unit="deg")
    mirror: bool = setting(False, help="horizontal flip, for a projector behind a screen")
    scale: float = setting(1.0, help="content scale about the window centre (the reference: 2)",
                           min=0.0, min_exclusive=True,
                           max=10.0)
    fullscreen: bool = setting(True, help="fullscreen participant window")
    display_hz: float = setting(60.0, help="UI refresh rate", min=1.0, max=500.0, unit="Hz")
    bar_full_scale_n: float = setting(0.0, help="force bar full scale; 0: the largest session target",
                                      min=0.0, max=500.0, unit="N")
    show_touch_buttons: bool = setting(True, help="on-screen Agree / Disagree during the decision window")
    hide_cursor: bool = setting(True, help="hide the cursor over the participant window")
    plot_window_s: float = setting(10.0, help="operator live plot history", min=0.0, min_exclusive=True,
                                   max=3600.0, unit="s")
    # A modifier chord, so a participant cannot hit them by accident.
    shortcut_pause: str = setting("Ctrl+Shift+P", help="operator shortcut: pause")
    shortcut_resume: str = setting("Ctrl+Shift+R", help="operator shortcut: resume")
    shortcut_abort: str = setting("Ctrl+Shift+A", help="operator shortcut: abort the session")
    shortcut_quit: str = setting("Ctrl+Shift+Q", help="operator shortcut: quit")
    shortcut_operator: str = setting("Ctrl+Shift+O", help="operator shortcut: show / raise the operator window")
    demo_press_key: str = setting("Space", help="demo: hold to press the emulated plate (or hold the mouse)")
    calibration_capture_s: float = setting(2.0, help="averaging time of each calibration reading",
                                           min=0.0, min_exclusive=True, max=60.0, unit="s")
    calibration_min_r2: float = setting(0.98, help="a cell fit below this is refused (weight missing or "
                                        "misplaced)", min=0.0, max=1.0)
    # `robopatient kiosk --demo`: every phase of the study, shortened for a visitor (--full: the study's).
    demo_familiarisation_trials: int = setting(2, help="demo: practice trials per voice", min=0, max=1000)
    demo_trials_per_voice: int = setting(6, help="demo: main trials per voice", min=1, max=10_000)
    demo_block_size: int = setting(2, help="demo: trials per block", min=1, max=10_000)
    demo_break_after_trial: int = setting(3, help="demo: break after this main trial; 0: none", min=0,
                                          max=10_000)
    demo_break_s: float = setting(10.0, help="demo: the mid-voice break", min=0.0, max=3600.0, unit="s")
    demo_voice_break_s: float = setting(15.0, help="demo: the break between voices", min=0.0, max=3600.0,
                                        unit="s")


# --------------------------------------------------------------------------- teaching


@dataclass(frozen=True)
class AbdomenConfig:
    """Where the phantom lies on the plate and how it is oriented (robopatient.teaching.abdomen).

    Plate coordinates are those of `plate.cell_positions_mm` (mm from the plate centre)."""

    centre_mm: list[float] = setting(default_factory=lambda: [0.0, 0.0],
                                     help="phantom centre on the plate (x, y); the study's phantom lay centred",
                                     min=-500.0, max=500.0, unit="mm", length=2)
    width_mm: float = setting(200.0, help="phantom size across the body (patient's right to left; the "
                              "reference study's phantom)", min=10.0,
                              max=1000.0, unit="mm")
    length_mm: float = setting(200.0, help="phantom size along the body (head to feet; the reference "
                               "study's phantom)", min=10.0, max=1000.0,
                               unit="mm")
    head_edge: Literal["+y", "-y", "+x", "-x"] = setting("+y", help="plate edge toward the patient's head")
    # Supine, head at +y, seen from above: the patient's right is at -x.
    patient_right: Literal["+y", "-y", "+x", "-x"] = setting("-x", help="plate edge on the patient's right")
    column_edges: list[float] = setting(default_factory=lambda: [1 / 3, 2 / 3], min=0.0, max=1.0, length=2,
                                        min_exclusive=True, max_exclusive=True,
                                        help="the two mid-clavicular lines, as fractions from the patient's right "
                                             "(judgement call: thirds of the phantom; move them to its landmarks)")
    row_edges: list[float] = setting(default_factory=lambda: [1 / 3, 2 / 3], min=0.0, max=1.0, length=2,
                                     min_exclusive=True, max_exclusive=True,
                                     help="subcostal and intertubercular lines, as fractions from the head "
                                          "(judgement call: thirds of the phantom; move them to its landmarks)")
    umbilicus: list[float] = setting(default_factory=lambda: [0.5, 0.5], min=0.0, max=1.0, length=2,
                                     help="umbilicus (quadrant centre) as fractions (across, along); "
                                     "judgement call: the phantom's centre")

    def footprint_mm(self) -> tuple[float, float]:
        """The phantom's extent along the plate's x and y axes."""
        along_x = self.head_edge in ("+x", "-x")
        return (self.length_mm, self.width_mm) if along_x else (self.width_mm, self.length_mm)

    def relations(self) -> Iterator[Broken]:
        if (self.head_edge in ("+x", "-x")) == (self.patient_right in ("+x", "-x")):
            yield Broken(("head_edge", "patient_right"), f"head_edge {self.head_edge!r} and patient_right "
                         f"{self.patient_right!r} must be perpendicular edges")
        for key, edges in (("column_edges", self.column_edges), ("row_edges", self.row_edges)):
            if not edges[0] < edges[1]:
                yield Broken((key,), f"two increasing fractions strictly between 0 and 1, got {list(edges)}")


# The teaching debrief's checklist items (teaching/debrief.py), named in `critical_items`.
CHECK_ITEM = Literal["asked_first", "light_coverage", "deep_coverage", "away_first", "tender_last", "responds_to_pain",
                     "gentle",
                     "severe_pain", "tender_repeats", "safe_force", "time", "conclusion", "signs"]

# Help prefix of the debrief's score weights.
WEIGHT = "score weight (judgement call after OSCE mark schemes): "


@dataclass(frozen=True)
class TeachingConfig:
    """The teaching mode (robopatient.teaching): force bands, pain levels, debrief score."""

    abdomen: AbdomenConfig = section(AbdomenConfig)
    case: str = setting("appendicitis", help="default case: a shipped case name or a case file")
    mode: Literal["practice", "assessment"] = setting("practice", help="assessment: the case is hidden")
    known_case: bool = setting(False, help="practice exams the instructor presets: name the case (its diagnosis) on "
                               "the trainee's start, exam and answer screens; off, the trainee must find it by "
                               "examining and it is named only in the debrief. The console's 'Known case' box "
                               "starts from this; assessments never name it")
    voice: str = setting("female", help="voice of the patient (a voice of the sound bank)")
    profiles: dict[str, str] = setting(default_factory=dict,
                                       help="voice -> voice profile file; a voice not listed uses the preset")
    data_dir: str = setting("robopatient-exams", help="folder of exam folders")
    tare_at_start: bool = setting(True, help="no-load tare (signal.tare_s) before each exam (board sources)")
    # The force bands: textbooks give light and deep palpation as depth (about 1 cm, 4-5 cm), not
    # force, and the force for a depth depends on the phantom: `teach calibrate` derives them from
    # an experienced examiner on the phantom in use. These defaults are for an uncalibrated phantom.
    touch_min_n: float = setting(3.0, help="a press begins when the force rises to this and ends when it falls "
                                 "below it (below it the centre of pressure is unreliable; judgement call)",
                                 min=0.0, max=50.0, unit="N")
    light_max_n: float = setting(15.0, help="light (superficial) palpation: a press whose peak is from touch_min_n "
                                 "up to this (default for an uncalibrated phantom; a judgement call)", min=1.0,
                                 max=100.0, unit="N")
    deep_min_n: float = setting(20.0, help="deep palpation: a press whose peak is at least this; a peak between "
                                "light_max_n and this is 'intermediate', reported and counted as neither (set both "
                                "equal for no gap; default for an uncalibrated phantom, a judgement call)",
                                min=1.0, max=150.0, unit="N")
    safe_limit_n: float = setting(45.0, help="more force than a trainee should use (the reference study's trainees "
                                  "averaged 42-46 N peaks: a habit to correct, not a pain threshold; default for an "
                                  "uncalibrated phantom, a judgement call)", min=1.0, max=200.0, unit="N")
    dwell_s: float = setting(0.5, help="a press examines its region in its band when held there (in the band, over "
                             "the region) this long: judgement call - long enough to feel the tissue and watch the "
                             "face; a 0.35 s dab is a touch, not an examination", min=0.0, max=10.0, unit="s")
    levels: list[float] = setting(default_factory=lambda: [20.0, 45.0, 70.0], min=0.0, max=100.0, length=3,
                                  help="pain at which the mild, moderate and severe sounds play; judgement "
                                  "call: thirds of the 0-100 scale above a painless fifth")
    rearm_drop: float = setting(10.0, help="a level sounds again only after pain fell this far below it "
                                     "(judgement call: a tenth of the scale, so a steady press does not repeat)",
                                min=0.0, max=100.0)
    refractory_s: float = setting(1.0, help="least time between two level sounds (a higher level than the last "
                                  "one sounded is never held back; judgement call: one cry a second)",
                                  min=0.0, max=30.0, unit="s")
    response_s: float = setting(1.0, help="after a moderate or severe reaction the force must fall by half within "
                                "this (TEACHING.md: 'about a second'; judgement call)", min=0.05, max=10.0, unit="s")
    jab_rate_n_per_s: float = setting(150.0, help="a press rising faster than this (20-80 % of its peak) is a jab: "
                                      "judgement call - a 25 N deep press reached in under about 0.25 s; careful "
                                      "presses rise at 30-100 N/s", min=1.0, max=10_000.0, unit="N/s")
    jab_min_n: float = setting(8.0, help="presses peaking below this are never jabs (a percussion tap of a few "
                                "newtons is meant to be quick; judgement call)", min=0.0, max=100.0, unit="N")
    jabs_allowed: int = setting(1, help="jabs tolerated in one exam (judgement call: one can be an accident; a "
                                "habit of jabbing is rough handling)", min=0, max=1000)
    severe_pain_max_s: float = setting(1.5, help="time at pain >= the severe level tolerated in one exam: more is "
                                       "pain kept up (judgement call)", min=0.0, max=600.0, unit="s")
    tender_repeats_allowed: int = setting(1, help="presses that hurt again on a region already found tender, per "
                                          "region (judgement call: one gentle re-check to localise)", min=0, max=100)
    safe_excess_allowed_s: float = setting(0.25, help="time above safe_limit_n tolerated (a momentary overshoot; "
                                           "judgement call)", min=0.0, max=600.0, unit="s")
    min_time_per_region_s: float = setting(1.5, help="the exam lasts at least this per region and band the case "
                                           "asks to examine (judgement call: a press held dwell_s plus moving on)",
                                           min=0.0, max=60.0, unit="s")
    pass_mark: float = setting(75.0, help="the score an exam must reach to pass (judgement call, as an OSCE "
                               "station's borderline mark), besides passing every critical item", min=0.0, max=100.0)
    critical_items: list[CHECK_ITEM] = setting(
        default_factory=lambda: ["gentle", "severe_pain", "safe_force", "conclusion"], unique=True,
        help="checklist items that fail the exam whatever the score (judgement call: rough handling, pain kept "
             "up, unsafe force and a wrong or missing conclusion)")
    # Weights (relative; judgement calls after OSCE mark schemes, where the examination's steps and the
    # conclusion carry most): light palpation and the conclusion a quarter each, deep palpation 15 %.
    score_light: float = setting(25.0, help=WEIGHT + "every region examined lightly", min=0.0)
    score_deep: float = setting(15.0, help=WEIGHT + "deeply where appropriate", min=0.0)
    score_away: float = setting(5.0, help=WEIGHT + "the first light and deep presses away from the pain",
                                min=0.0)
    score_order: float = setting(10.0, help=WEIGHT + "the tender area examined last", min=0.0)
    score_response: float = setting(10.0, help=WEIGHT + "easing off after a moderate or severe reaction",
                                    min=0.0)
    score_gentle: float = setting(5.0, help=WEIGHT + "no jabs", min=0.0)
    score_severe: float = setting(10.0, help=WEIGHT + "little time at severe pain", min=0.0)
    score_repeats: float = setting(5.0, help=WEIGHT + "a tender region not pressed again and again", min=0.0)
    score_force: float = setting(10.0, help=WEIGHT + "force within the safe limit", min=0.0)
    score_time: float = setting(5.0, help=WEIGHT + "adequate time for the regions examined", min=0.0)
    score_answer: float = setting(25.0, help=WEIGHT + "the conclusion (where it is tender, or nowhere, or "
                                  "generalised)", min=0.0)
    score_signs: float = setting(5.0, help=WEIGHT + "the signs named were found", min=0.0)
    score_asked: float = setting(5.0, help="score weight: asked where it hurts before touching (judgement call: "
                                 "a step of every mark scheme, weighed as the other single steps)", min=0.0)
    excess_zero_s: float = setting(2.0, help="time above the safe limit at which the force item's credit "
                                        "reaches 0 (judgement call: a sustained unsafe press loses the item)",
                                   min=0.0, min_exclusive=True, max=600.0, unit="s")
    max_duration_s: float = setting(600.0, help="an exam still examining after this ends (kiosk left alone)",
                                    min=1.0, max=7200.0, unit="s")
    debrief_points: int = setting(400, help="points of the debrief's path and force curves", min=10, max=100_000)
    virtual_step_s: float = setting(0.05, help="--fast: virtual-clock step", min=0.001, max=1.0, unit="s")
    seed: int = setting(0, help="seed of the random trainee")
    # The patient's signs (robopatient.teaching.pain). Judgement calls, each with its reason.
    breath_s: float = setting(2.0, help="a deep breath in (Murphy's sign) takes this long; judgement call: an "
                              "adult's deep inspiration lasts about 2 s", min=0.2, max=10.0, unit="s")
    tap_max_n: float = setting(12.0, help="percussion: a tap peaks at no more than this; judgement call: light "
                               "finger percussion is a few newtons, a press twice that", min=1.0, max=100.0,
                               unit="N")
    tap_max_s: float = setting(0.25, help="percussion: a tap stays above touch_min_n no longer than this; "
                               "judgement call: a percussion stroke is brief, a light press lasts over 0.5 s",
                               min=0.02, max=2.0, unit="s")
    sign_near_spreads: float = setting(1.5, help="a sign is tested at its site within this many of the site's "
                                       "spreads; judgement call: a hand is about 1.5 spreads of a 20 mm site wide",
                                       min=0.1, max=10.0)
    force_scale: float = setting(1.0, help="the phantom's stiffness against the one the cases were written for: "
                                 "every case force times this (teach calibrate writes it); 1 = uncalibrated",
                                 min=0.1, max=10.0)
    calibration: str = setting("", help="a file written by `teach calibrate` whose bands, dwell, limit and "
                               "force scale replace these settings (relative to the config file); '' = none")
    key_ask: str = setting("A", help="exam screen key: ask the patient where it hurts (also a button)")
    key_inspire: str = setting("B", help="exam screen key: ask the patient to breathe in (Murphy's sign)")
    key_cough: str = setting("C", help="exam screen key: ask the patient to cough (cough tenderness)")
    history_in_assessment: bool = setting(True, help="show the case's history at the start of an assessment "
                                          "exam (false: the trainee examines without it)")

    def relations(self) -> Iterator[Broken]:
        if any(b <= a for a, b in zip(self.levels, self.levels[1:])):
            yield Broken(("levels",), f"3 increasing pain values (mild, moderate, severe), got {self.levels}")
        # Light palpation is touch_min_n..light_max_n, deep from deep_min_n (equal: no intermediate gap),
        # and the safe limit above.
        for low, high, equal_ok in (("touch_min_n", "light_max_n", False), ("light_max_n", "deep_min_n", True),
                                    ("deep_min_n", "safe_limit_n", False)):
            a, b = getattr(self, low), getattr(self, high)
            if a > b or (a == b and not equal_ok):
                yield Broken((low, high), f"the force bands must not overlap: {low} ({a} N) must be "
                             f"{'at most' if equal_ok else 'below'} {high} ({b} N)")


# --------------------------------------------------------------------------- analysis


@dataclass(frozen=True)
class AnalysisConfig:
    """`robopatient analyze`: windows and data-quality thresholds (floor: signal.floor_n)."""

    window_trials: int = setting(24, help="compare the first and the last N main trials of each voice",
                                 min=1, max=10_000)
    rest_window_s: float = setting(0.1, help="resting level = median force over the trace's first ...",
                                   min=0.0, min_exclusive=True, max=10.0, unit="s")
    floor_tolerance_n: float = setting(0.5, help="'at the floor' = within this of signal.floor_n",
                                       min=0.0, max=50.0, unit="N")
    mostly_missing_fraction: float = setting(0.5, help="warn when more answers than this are missing",
                                             min=0.0, max=1.0)
    short_trace_fraction: float = setting(0.95, help="warn below this fraction of the session's median "
                                          "trace length", min=0.0, max=1.0)
    alpha: float = setting(0.05, help="significance level of the report's sentences", min=0.0, min_exclusive=True,
                           max=1.0, max_exclusive=True)


# --------------------------------------------------------------------------- selftest


@dataclass(frozen=True)
class SelftestConfig:
    """`robopatient selftest`: how long each check runs and what counts as a pass."""

    source_s: float = setting(2.5, help="board check: long enough for two DIAG reports (1 s period)",
                              min=0.0, min_exclusive=True, max=600.0, unit="s")
    rate_tolerance: float = setting(0.05, help="measured sample rate within this fraction of the "
                                    "configured one", min=0.0, max=1.0)
    audio_latency_max_ms: float = setting(50.0, help="cue trigger to first sample at the DAC",
                                          min=0.0, min_exclusive=True,
                                          max=10_000.0, unit="ms")
    audio_timeout_s: float = setting(2.0, help="a stream that has not called back by then is not running",
                                     min=0.0, min_exclusive=True, max=600.0, unit="s")
    display_timeout_s: float = setting(30.0, help="Qt start-up in a child process (a bundle's first start "
                                       "is slow)", min=0.0, min_exclusive=True, max=600.0, unit="s")
    # A 1 kHz session (252 trials, traces as text) takes ~200 MB; leave room for several.
    min_free_mb: float = setting(1000.0, help="free space needed in the data folder", min=0.0, unit="MB")
    session_trials: int = setting(5, help="autopilot trials run headless on a virtual clock", min=1,
                                  max=10_000)
    session_timeout_s: float = setting(120.0, help="time allowed for those trials", min=0.0, min_exclusive=True,
                                       max=3600.0, unit="s")


# --------------------------------------------------------------------------- records (external systems)


@dataclass(frozen=True)
class XapiConfig:
    """Exam records as xAPI 1.0.3 statements to the school's learning record store (off while
    `endpoint` is empty). The password comes from `password_file`, else the environment variable
    ROBOPATIENT_XAPI_PASSWORD; it is never written to a log."""

    endpoint: str = setting("", help="the LRS's xAPI base URL, e.g. \"http://127.0.0.1:8100/xAPI/\"; empty: off")
    username: str = setting("", help="HTTP basic auth user at the LRS")
    password_file: str = setting("", help="a file holding the LRS password (first line); empty: the environment "
                                 "variable ROBOPATIENT_XAPI_PASSWORD")
    account_home_page: str = setting("https://robopatient.example/trainees",
                                     help="the actor: an account named by the trainee id under this home page")
    activity_base: str = setting("https://robopatient.example/xapi/",
                                 help="activity ids: <base>case/<case name>; extensions: <base>extension/<name>")
    timeout_s: float = setting(10.0, help="one request to the LRS gives up after this long", min=0.0,
                               min_exclusive=True, max=600.0, unit="s")
    batch: int = setting(50, help="statements sent in one request", min=1, max=1000)
    retry_min_s: float = setting(5.0, help="background sending: first wait after a failure (doubling)",
                                 min=0.0, min_exclusive=True, max=3600.0, unit="s")
    retry_max_s: float = setting(600.0, help="background sending: longest wait between attempts", min=0.0,
                                 min_exclusive=True, max=86_400.0, unit="s")

    def relations(self) -> Iterator[Broken]:
        if self.retry_min_s > self.retry_max_s:
            yield Broken(("retry_min_s", "retry_max_s"), f"the first wait ({self.retry_min_s:g} s) is longer than "
                         f"the longest ({self.retry_max_s:g} s)")


@dataclass(frozen=True)
class LslConfig:
    """Lab Streaming Layer outlets (robopatient-force, robopatient-markers) for lab recorders."""

    enabled: bool = setting(False, help="publish the force and marker streams in monitor, session run, "
                            "teach run and the kiosk")
    source_id: str = setting("robopatient", help="stream source id (a recorder re-finds a restarted stream by it); "
                             "suffixed -force / -markers")


@dataclass(frozen=True)
class RecordsConfig:
    """What the kiosk sends to its users' systems: xAPI statements, LSL streams (both off by default)."""

    xapi: XapiConfig = section(XapiConfig)
    lsl: LslConfig = section(LslConfig)


@dataclass(frozen=True)
class Config:
    """Every setting of the program; a TOML file overrides any subset."""

    plate: PlateConfig = section(PlateConfig)
    acquisition: AcquisitionConfig = section(AcquisitionConfig)
    signal: SignalConfig = section(SignalConfig)
    learning: LearningConfig = section(LearningConfig)
    audio: AudioConfig = section(AudioConfig)
    face: FaceConfig = section(FaceConfig)
    session: SessionConfig = section(SessionConfig)
    ui: UIConfig = section(UIConfig)
    kiosk: KioskConfig = section(KioskConfig)
    analysis: AnalysisConfig = section(AnalysisConfig)
    teaching: TeachingConfig = section(TeachingConfig)
    selftest: SelftestConfig = section(SelftestConfig)
    records: RecordsConfig = section(RecordsConfig)

    def relations(self) -> Iterator[Broken]:
        abdomen, half = self.teaching.abdomen, self.plate.plate_size_mm / 2
        for axis, centre, extent in zip("xy", abdomen.centre_mm, abdomen.footprint_mm()):
            if abs(centre) + extent / 2 > half:
                yield Broken(("teaching.abdomen.centre_mm", "teaching.abdomen.width_mm", "teaching.abdomen.length_mm",
                              "plate.plate_size_mm"), f"the phantom reaches {centre:+g} +- {extent / 2:g} mm "
                             f"along {axis}, off the {self.plate.plate_size_mm:g} mm plate (+-{half:g} mm)")
                return
        learning, audio = self.learning, self.audio
        if audio.continuous_slots == 0:
            if learning.action_space == "continuous":
                yield Broken(("learning.action_space", "audio.continuous_slots"),
                             "continuous actions are rendered on demand: audio.continuous_slots must be > 0")
            # The session plays the discrete grid and the practice sound; off the audio grid needs a slot.
            for key, practice in (("amplitudes", "amplitude"), ("pitches", "pitch")):
                values = [*getattr(learning, key), getattr(self.session, f"familiarisation_{practice}")]
                grid = getattr(audio, key)
                off = [v for v in dict.fromkeys(values) if not any(math.isclose(v, g, rel_tol=1e-4) for g in grid)]
                if off:
                    yield Broken((f"learning.{key}", f"session.familiarisation_{practice}", f"audio.{key}",
                                  "audio.continuous_slots"),
                                 f"{off} not rendered in advance, and no slot to render them on demand: add them "
                                 f"to audio.{key} or set audio.continuous_slots > 0")
