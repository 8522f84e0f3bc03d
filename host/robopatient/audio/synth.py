"""Acoustic synthesis of the default pain vocalisations (source-filter model).

A source-filter voice, hand-written because no maintained Python package synthesises a voice
from acoustic parameters without a trained model or a GPL engine:

- glottal source: Rosenberg flow pulses, one per glottal period, periods following an F0
  contour with jitter (random period perturbation) and shimmer (random pulse amplitude);
  the flow's derivative is the excitation (it includes the lip-radiation tilt);
- aspiration: white noise gated by the glottal opening, plus a little steady breath;
- vocal tract: a cascade of four Klatt resonators (formants) for the vowel;
- an amplitude envelope (raised-cosine attack and release, slow decay in between).

More pain = higher F0, more F0 movement (a bigger rise and fall, tremor), louder, more breath.
Every call is deterministic: the noise comes from a generator seeded per call.
`sounds/make_default_voices.py` writes the six shipped WAVs with `write_default_voices`.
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
}


@dataclass(frozen=True)
class PainCall:
    """One vocalisation: the vowel, the F0 contour and the voice quality."""

    name: str
    voice: str  # "male" | "female"
    vowel: str  # "u" moan, "@" groan, "a" cry
    duration_s: float
    f0_start_hz: float
    f0_peak_hz: float
    f0_end_hz: float
    peak_at: float  # where the F0 peak sits, as a fraction of the duration
    tremor_depth: float  # fraction of F0, at tremor_hz
    jitter: float  # period perturbation, fraction (1 sigma)
    shimmer: float  # pulse amplitude perturbation, fraction (1 sigma)
    breath: float  # aspiration level relative to voicing
    level: float  # relative peak level: more pain is louder
    attack_s: float
    release_s: float
    seed: int
    tremor_hz: float = 5.5
    open_quotient: float = 0.6  # fraction of the period the glottis is open


# Low, medium and high pain for each voice; F0 stays in 100-150 Hz (male), 200-300 Hz (female).
DEFAULT_CALLS: tuple[PainCall, ...] = (
    PainCall("male_moan", "male", "u", 1.30, 102, 114, 100, 0.35, 0.010, 0.008, 0.05, 0.08,
             0.55, 0.10, 0.35, seed=11),
    PainCall("male_groan", "male", "@", 1.15, 106, 132, 104, 0.30, 0.018, 0.012, 0.08, 0.12,
             0.75, 0.06, 0.30, seed=12),
    PainCall("male_cry", "male", "a", 0.95, 112, 145, 108, 0.25, 0.025, 0.015, 0.10, 0.18,
             1.00, 0.03, 0.25, seed=13, open_quotient=0.5),
    PainCall("female_moan", "female", "u", 1.30, 205, 228, 202, 0.35, 0.010, 0.008, 0.05, 0.10,
             0.55, 0.10, 0.35, seed=21, open_quotient=0.7),
    PainCall("female_groan", "female", "@", 1.15, 212, 262, 206, 0.30, 0.018, 0.012, 0.08, 0.14,
             0.75, 0.06, 0.30, seed=22, open_quotient=0.65),
    PainCall("female_cry", "female", "a", 0.95, 225, 288, 212, 0.25, 0.025, 0.015, 0.10, 0.20,
             1.00, 0.03, 0.25, seed=23, open_quotient=0.6),
)

RMS_REF = 0.18  # RMS of a level-1 call (-15 dBFS): its peaks stay below -1 dBFS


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
    ts = np.arange(n) / fs
    k = np.searchsorted(starts_a, ts, side="right") - 1
    tau = (ts - starts_a[k]) / periods_a[k]  # phase in the period, 0..1
    opening = call.open_quotient * 0.7  # 70 % of the open phase opening, 30 % closing
    closing = call.open_quotient * 0.3
    flow = np.where(tau < opening, 0.5 - 0.5 * np.cos(np.pi * tau / opening),
                    np.where(tau < opening + closing,
                             np.cos(0.5 * np.pi * (tau - opening) / closing), 0.0))
    return flow * amps[k]


def _resonator(x: np.ndarray, freq: float, bw: float, fs: int) -> np.ndarray:
    """Klatt's two-pole resonator with unity gain at DC."""
    c = -np.exp(-2 * np.pi * bw / fs)
    b = 2 * np.exp(-np.pi * bw / fs) * np.cos(2 * np.pi * freq / fs)
    a = 1.0 - b - c
    return signal.lfilter([a], [1.0, -b, -c], x)


def _envelope(call: PainCall, n: int, fs: int) -> np.ndarray:
    t = np.arange(n) / fs
    attack = 0.5 - 0.5 * np.cos(np.pi * np.clip(t / call.attack_s, 0.0, 1.0))
    release = 0.5 - 0.5 * np.cos(np.pi * np.clip((call.duration_s - t) / call.release_s, 0.0, 1.0))
    decay = 1.0 - 0.2 * t / call.duration_s
    return attack * release * decay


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
    freqs, bws = FORMANTS[(call.voice, call.vowel)]
    tract = source
    for f, bw in zip(freqs, bws):
        tract = _resonator(tract, f, bw, fs)
    # A little breath that bypasses the tract (heard as breathiness), band-limited 1-6 kHz.
    sos = signal.butter(2, [1000, 6000], btype="bandpass", fs=fs, output="sos")
    breath = signal.sosfilt(sos, rng.standard_normal(n))
    tract_rms = np.sqrt(np.mean(tract**2))
    out = (tract + 0.5 * call.breath * tract_rms * breath / np.sqrt(np.mean(breath**2))) * _envelope(call, n, fs)
    out = signal.sosfilt(signal.butter(2, 60, btype="highpass", fs=fs, output="sos"), out)
    return out * (RMS_REF * call.level / np.sqrt(np.mean(out**2)))


def write_default_voices(folder: str | Path, fs: int = SAMPLERATE) -> list[Path]:
    """Write the six default calls as 16-bit mono WAVs; returns the paths."""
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
