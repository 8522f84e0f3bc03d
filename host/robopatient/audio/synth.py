"""Acoustic synthesis of the default pain vocalisations (source-filter model).

A source-filter voice, hand-written because no maintained Python package synthesises a voice
from acoustic parameters without a trained model or a GPL engine:

- glottal source: Rosenberg flow pulses, one per glottal period, periods following an F0
  contour with jitter (random period perturbation) and shimmer (random pulse amplitude);
  the flow's derivative is the excitation (it includes the lip-radiation tilt);
- aspiration: white noise gated by the glottal opening, plus a little steady breath;
- vocal tract: a cascade of four Klatt resonators (formants) gliding from one vowel to another;
- an amplitude envelope (abrupt raised-cosine attack, held, then a fall of `decay_db`, release);
- a soft limiter on the peaks (CREST_LIMIT), so the bank can bring the loudest call to its
  target RMS without reaching its peak limit.

More pain = higher F0, more F0 movement (a bigger rise and fall, tremor), louder, more breath.
Every call is deterministic: the noise comes from a generator seeded per call.
`sounds/make_default_voices.py` writes the twelve shipped WAVs with `write_default_voices`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal

SAMPLERATE = 48_000

# Formant frequencies and bandwidths (Hz), F1..F4, from the classic vowel tables
# (Peterson & Barney 1952; Hillenbrand et al. 1995); schwa = the neutral tube.
FORMANTS: dict[tuple[str, str], tuple[tuple[float, ...], tuple[float, ...]]] = {
    ("male", "u"): ((300.0, 870.0, 2240.0, 3300.0), (60.0, 80.0, 120.0, 200.0)),
    ("male", "@"): ((500.0, 1500.0, 2500.0, 3500.0), (70.0, 90.0, 130.0, 200.0)),
    ("male", "a"): ((730.0, 1090.0, 2440.0, 3400.0), (80.0, 100.0, 140.0, 200.0)),
    ("female", "u"): ((370.0, 950.0, 2670.0, 3900.0), (70.0, 90.0, 140.0, 220.0)),
    ("female", "@"): ((560.0, 1700.0, 2800.0, 4000.0), (80.0, 100.0, 150.0, 220.0)),
    ("female", "a"): ((850.0, 1220.0, 2810.0, 4000.0), (90.0, 110.0, 160.0, 220.0)),
    ("male", "ae"): ((660.0, 1720.0, 2410.0, 3400.0), (80.0, 100.0, 140.0, 200.0)),
    ("female", "ae"): ((860.0, 2050.0, 2850.0, 4000.0), (90.0, 110.0, 160.0, 220.0)),
}
FORMANT_BLOCK_S = 0.005  # moving formants: the resonators' coefficients change every 5 ms


@dataclass(frozen=True)
class PainCall:
    """One vocalisation: the vowel (gliding to a second one), the F0 contour, the voice quality."""

    name: str
    voice: str  # "male" | "female"
    vowel: str  # at the start: "u", "@", "a" or "ae"
    vowel_end: str  # at the end: the formants glide from `vowel` to this one
    duration_s: float
    f0_start_hz: float
    f0_peak_hz: float
    f0_end_hz: float
    peak_at: float  # where the F0 peak sits, as a fraction of the duration
    tremor_depth: float  # fraction of F0, at tremor_hz
    jitter: float  # period perturbation, fraction (1 sigma)
    shimmer: float  # pulse amplitude perturbation, fraction (1 sigma)
    roughness: float  # period-doubling: alternate pulses louder and softer by this fraction
    breath: float  # aspiration level relative to voicing
    level: float  # relative level: more pain is louder
    decay_db: float  # the envelope falls by this much from the end of the hold to the end
    seed: int
    attack_s: float = 0.012  # abrupt onset
    release_s: float = 0.08
    hold: float = 0.2  # the call holds its level for this fraction of the duration, then decays
    tremor_hz: float = 7.0
    open_quotient: float = 0.5  # fraction of the period the glottis is open
    closing: float = 0.15  # fraction of the open phase that closes: short = bright


# Pain is high, moving and loud (Lautenbacher et al. 2017; Raine et al. 2019): F0 rises fast to
# a peak and falls, the onset is abrupt, the voice rough and breathy, the vowel opens and closes.
# Study tracks (low, medium, high pain) first, then the graded set for teaching.
def _calls(voice: str, f0: float, seed: int) -> tuple[PainCall, ...]:
    v = voice
    return (
        PainCall(f"{v}_moan", v, "@", "u", 1.10, 0.78 * f0, 1.30 * f0, 0.80 * f0, 0.22, 0.02,
                 0.012, 0.06, 0.0, 0.50, 0.55, 28.0, seed + 1),
        PainCall(f"{v}_groan", v, "a", "@", 0.95, 0.80 * f0, 1.50 * f0, 0.85 * f0, 0.20, 0.03,
                 0.015, 0.08, 0.0, 0.50, 0.75, 29.0, seed + 2),
        PainCall(f"{v}_cry", v, "ae", "a", 0.85, 0.85 * f0, 1.75 * f0, 0.95 * f0, 0.18, 0.04,
                 0.02, 0.10, 0.02, 0.60, 1.00, 30.0, seed + 3),
        PainCall(f"{v}_mild", v, "@", "@", 0.80, 0.75 * f0, 1.25 * f0, 0.76 * f0, 0.25, 0.015,
                 0.010, 0.05, 0.0, 0.40, 0.40, 28.0, seed + 4),
        PainCall(f"{v}_moderate", v, "a", "@", 0.90, 0.80 * f0, 1.50 * f0, 0.85 * f0, 0.20, 0.03,
                 0.015, 0.08, 0.0, 0.50, 0.70, 29.0, seed + 5),
        PainCall(f"{v}_severe", v, "ae", "a", 1.00, 0.85 * f0, 1.80 * f0, 0.95 * f0, 0.15, 0.04,
                 0.02, 0.11, 0.03, 0.65, 1.00, 30.0, seed + 6),
    )


DEFAULT_CALLS: tuple[PainCall, ...] = _calls("male", 215.0, 10) + _calls("female", 360.0, 20)
STUDY_TRACKS = ("moan", "groan", "cry")  # low, medium, high pain: track index 0, 1, 2
LEVEL_TRACKS = ("mild", "moderate", "severe")  # the graded set, in bank.PAIN_LEVELS order

RMS_REF = 0.1  # RMS of a level-1 call (-20 dBFS)
CREST_LIMIT = 3.5  # soft-limit peaks to this x the sounding RMS (the bank allows 5: -6 dBFS at -20)


def f0_contour(call: PainCall, t: np.ndarray) -> np.ndarray:
    """F0 in Hz at times `t`: raised-cosine rise to the peak, fall to the end, plus tremor."""
    u = np.clip(t / call.duration_s, 0.0, 1.0)
    p = call.peak_at
    rise = 0.5 - 0.5 * np.cos(np.pi * np.clip(u / p, 0.0, 1.0))
    fall = 0.5 - 0.5 * np.cos(np.pi * np.clip((u - p) / (1.0 - p), 0.0, 1.0))
    base = np.where(u < p, call.f0_start_hz + (call.f0_peak_hz - call.f0_start_hz) * rise,
                    call.f0_peak_hz + (call.f0_end_hz - call.f0_peak_hz) * fall)
    # Tremor is kept inside the contour's range so F0 never leaves the voice's band.
    return base * (1.0 + call.tremor_depth * np.sin(2 * np.pi * call.tremor_hz * t) * np.sin(np.pi * u))


def _glottal_flow(call: PainCall, n: int, fs: int, rng: np.random.Generator) -> np.ndarray:
    """Rosenberg flow pulses with jitter and shimmer; returns the flow (0..~1)."""
    starts, periods = [], []
    t = 0.0
    while t < n / fs:
        period = (1.0 / float(f0_contour(call, np.array([t]))[0])) * (1.0 + call.jitter * rng.standard_normal())
        starts.append(t)
        periods.append(period)
        t += period
    starts_a, periods_a = np.array(starts), np.array(periods)
    amps = 1.0 + call.shimmer * rng.standard_normal(len(starts_a))
    amps *= 1.0 + call.roughness * (-1.0) ** np.arange(len(starts_a))  # period doubling
    ts = np.arange(n) / fs
    k = np.searchsorted(starts_a, ts, side="right") - 1
    tau = (ts - starts_a[k]) / periods_a[k]  # phase in the period, 0..1
    opening = call.open_quotient * (1.0 - call.closing)
    closing = call.open_quotient * call.closing
    flow = np.where(tau < opening, 0.5 - 0.5 * np.cos(np.pi * tau / opening),
                    np.where(tau < opening + closing,
                             np.cos(0.5 * np.pi * (tau - opening) / closing), 0.0))
    return flow * amps[k]


def _resonator(x: np.ndarray, freq: np.ndarray, bw: np.ndarray, fs: int) -> np.ndarray:
    """Klatt's two-pole resonator with unity gain at DC; `freq` and `bw` per FORMANT_BLOCK_S block
    (the filter state carries over, so a moving formant does not click)."""
    n = int(FORMANT_BLOCK_S * fs)
    out = np.empty_like(x)
    zi = np.zeros(2)
    for k, start in enumerate(range(0, len(x), n)):
        c = -np.exp(-2 * np.pi * bw[k] / fs)
        b = 2 * np.exp(-np.pi * bw[k] / fs) * np.cos(2 * np.pi * freq[k] / fs)
        out[start:start + n], zi = signal.lfilter([1.0 - b - c], [1.0, -b, -c], x[start:start + n], zi=zi)
    return out


def formant_tracks(call: PainCall, n: int, fs: int) -> tuple[np.ndarray, np.ndarray]:
    """(F1..F4, B1..B4) per 5 ms block: a raised-cosine glide from `vowel` to `vowel_end`."""
    blocks = -(-n // int(FORMANT_BLOCK_S * fs))
    u = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0.0, 1.0, blocks))[:, None]
    (f0, b0), (f1, b1) = FORMANTS[(call.voice, call.vowel)], FORMANTS[(call.voice, call.vowel_end)]
    return np.array(f0) + (np.array(f1) - np.array(f0)) * u, np.array(b0) + (np.array(b1) - np.array(b0)) * u


def _envelope(call: PainCall, n: int, fs: int) -> np.ndarray:
    t = np.arange(n) / fs
    attack = 0.5 - 0.5 * np.cos(np.pi * np.clip(t / call.attack_s, 0.0, 1.0))
    release = 0.5 - 0.5 * np.cos(np.pi * np.clip((call.duration_s - t) / call.release_s, 0.0, 1.0))
    # Held, then falling: the loud part carries the level, so the peaks stay near the RMS (a
    # decay from the onset on would put the peaks 8 x above it and cost the bank 4-5 dB).
    u = np.clip((t / call.duration_s - call.hold) / (1.0 - call.hold), 0.0, 1.0)
    return attack * release * 10 ** (-call.decay_db * u / 20)


def synthesise(call: PainCall, fs: int = SAMPLERATE) -> np.ndarray:
    """The vocalisation as float64 mono at `fs`, RMS = RMS_REF x call.level."""
    rng = np.random.default_rng(call.seed)
    n = int(round(call.duration_s * fs))
    flow = _glottal_flow(call, n, fs, rng)
    voicing = np.diff(flow, prepend=0.0) * fs / 1000.0  # flow derivative, scaled to ~unity
    noise = rng.standard_normal(n)
    aspiration = noise * (0.3 + 0.7 * flow / max(flow.max(), 1e-9))
    voicing_rms = np.sqrt(np.mean(voicing**2))
    source = voicing + call.breath * voicing_rms * aspiration
    freqs, bws = formant_tracks(call, n, fs)
    tract = source
    for i in range(freqs.shape[1]):
        tract = _resonator(tract, freqs[:, i], bws[:, i], fs)
    # A little breath that bypasses the tract (heard as breathiness), band-limited 1-6 kHz.
    sos = signal.butter(2, [1000, 6000], btype="bandpass", fs=fs, output="sos")
    breath = signal.sosfilt(sos, rng.standard_normal(n))
    tract_rms = np.sqrt(np.mean(tract**2))
    out = (tract + 0.5 * call.breath * tract_rms * breath / np.sqrt(np.mean(breath**2))) * _envelope(call, n, fs)
    out = signal.sosfilt(signal.butter(2, 60, btype="highpass", fs=fs, output="sos"), out)
    return soft_limit(out, fs) * (RMS_REF * call.level / np.sqrt(np.mean(out**2)))


def soft_limit(x: np.ndarray, fs: int) -> np.ndarray:
    """Peaks above CREST_LIMIT x the sounding RMS bent down smoothly (tanh), then the RMS
    restored: the bank's peak limit then leaves the loudest call at its target RMS."""
    from robopatient.audio.bank import sounding_rms

    ceiling = CREST_LIMIT * sounding_rms(x, fs)
    y = ceiling * np.tanh(x / ceiling)
    return y * (np.sqrt(np.mean(x**2)) / np.sqrt(np.mean(y**2)))


def write_default_voices(folder: str | Path, fs: int = SAMPLERATE) -> list[Path]:
    """Write the default calls (study tracks and graded set) as 16-bit mono WAVs; returns the paths."""
    import soundfile as sf  # only the writer needs it

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for call in DEFAULT_CALLS:
        path = folder / f"{call.name}.wav"
        sf.write(path, to_int16(synthesise(call, fs)), fs, subtype="PCM_16")
        paths.append(path)
    return paths


def to_int16(x: np.ndarray) -> np.ndarray:
    """Round to 16-bit samples (no dither, so the files are reproducible)."""
    return np.round(np.clip(x, -1.0, 1.0) * 32767.0).astype(np.int16)
