"""Listening-proxy measures of a vocalisation: pitch, its movement, brightness, envelope, voice quality.

Small pure functions on mono float arrays. Hand-written because the field's libraries do not fit
the bundle: Praat through parselmouth is GPL-3; librosa's pyin pulls numba and llvmlite; the
definitions below are the textbook ones, short in numpy:

- F0: YIN (de Cheveigne & Kawahara 2002) in 40 ms frames every 10 ms, the dip chosen by a
  Viterbi path over neighbouring frames (no octave jumps), parabolic refinement; a frame is
  voiced when its periodicity 1 - d' >= 0.45 and it is within 30 dB of the loudest one;
  `f0_ratio` compares two renderings frame by frame;
- F0 spread: 95th / 5th percentile of the voiced frames' F0;
- spectral centroid: of the whole file's average amplitude spectrum, 50 Hz-8 kHz (the speech
  band: above it a recording holds mostly its noise floor, a 16-bit file its dither);
- RMS envelope in 10 ms frames (dB re the loudest frame); envelope spread: the standard
  deviation of the frames above -30 dB; onset: from the first frame above -30 dB to the first
  frame within 3 dB of the peak;
- jitter and shimmer (local): mean |difference| of consecutive glottal periods (amplitudes),
  over their mean; periods found cycle by cycle as the lag that best correlates one cycle with
  the next (sub-sample), amplitudes as the cycle's RMS;
- HNR: 10 log10(r / (1 - r)) from the periodicity r, median over voiced frames;
- formants F1, F2: the poles of an all-pole model fitted to the harmonics only (discrete
  all-pole modelling, El-Jaroudi & Makhoul 1991), the harmonics read along the F0 contour and
  pooled over 0.2 s windows, so a moving F0 samples the envelope densely (`formant_track`;
  `formant_ratio` compares two renderings window by window). LPC of the long-term spectrum,
  used before, follows the harmonics of a high voice: it read 400-500 Hz vowels up to 50 % off.
  Measured on vowels of known formants (tests/audio/test_measures.py): F0 moving +-25 %, within
  3.5 % at 100-500 Hz; steady F0, within 2 % up to 200 Hz, 6.4 % at 300 Hz, and not determined
  at 400-500 Hz (an F1 between two harmonics 500 Hz apart); nor where F0 rises above F1.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import NamedTuple, Sequence

import numpy as np
from scipy import linalg

ANALYSIS_RATE = 48_000
F0_MIN, F0_MAX = 75.0, 1100.0
F0_FRAME_S, HOP_S = 0.04, 0.01
ENV_FRAME_S = 0.01
SOUNDING_DB = -30.0
VOICED_R = 0.45
CENTROID_MAX_HZ = 8000.0
OCTAVE_COST = 0.03  # d' per octave of lag: shorter lags (higher F0) favoured a little
JUMP_COST = 0.3  # d' per octave of F0 change between neighbouring 10 ms frames
YIN_CANDIDATES = 6  # dips per frame the path may choose from
YIN_ELIGIBLE = 0.25  # ... those within this d' of the frame's deepest


@dataclass(frozen=True)
class VoiceMeasures:
    duration_s: float
    f0_median_hz: float
    f0_spread: float  # 95th / 5th percentile
    centroid_hz: float
    envelope_spread_db: float
    onset_s: float
    voiced_fraction: float
    jitter: float  # fraction
    shimmer: float  # fraction
    hnr_db: float
    rms_dbfs: float  # over the sounding 10 ms frames

    def as_dict(self) -> dict[str, float]:
        return {k: round(float(v), 4) for k, v in asdict(self).items()}


def to_analysis_rate(x: np.ndarray, fs: float) -> np.ndarray:
    from robopatient.audio.variants import resample

    return resample(np.asarray(x, np.float32), fs, ANALYSIS_RATE).astype(np.float64)


def _frames(x: np.ndarray, n: int, hop: int) -> np.ndarray:
    if len(x) < n:
        x = np.pad(x, (0, n - len(x)))
    count = 1 + (len(x) - n) // hop
    idx = np.arange(n)[None, :] + hop * np.arange(count)[:, None]
    return x[idx]


def envelope_db(x: np.ndarray, fs: float, frame_s: float = ENV_FRAME_S) -> np.ndarray:
    """RMS per `frame_s` frame (non-overlapping), in dB re the loudest frame."""
    n = max(1, int(round(frame_s * fs)))
    rms = np.sqrt(np.mean(_frames(np.asarray(x, np.float64), n, n) ** 2, axis=1))
    return 20 * np.log10(np.maximum(rms, 1e-12) / max(rms.max(), 1e-12))


def envelope_spread_db(env: np.ndarray) -> float:
    return float(np.std(env[env > SOUNDING_DB]))


def onset_s(env: np.ndarray, frame_s: float = ENV_FRAME_S) -> float:
    """Time from the first frame above -30 dB to the first frame within 3 dB of the peak."""
    start = int(np.argmax(env > SOUNDING_DB))
    top = int(np.argmax(env >= -3.0))
    return max(0, top - start) * frame_s


def f0_track(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times s, F0 Hz with NaN where unvoiced, periodicity r) per 10 ms frame.

    The period is YIN's (de Cheveigne & Kawahara 2002): a dip of the cumulative-mean-normalised
    difference d'(lag) of a 40 ms frame, chosen along the frames by `_best_path`, refined by a
    parabola. r = 1 - d' there: the share of the frame's power that repeats (~ S / (S + N)); a
    frame is voiced when r >= VOICED_R and it is within 30 dB of the loudest frame. Hand-written
    rather than librosa's pyin (numba and llvmlite in the bundle) or Praat (GPL-3)."""
    x = np.asarray(x, np.float64)
    n, hop = int(F0_FRAME_S * fs), int(HOP_S * fs)
    lo, hi = int(fs / F0_MAX), int(fs / F0_MIN)
    w = n - hi - 1  # the difference is summed over w samples at every lag up to hi
    frames = _frames(x, n, hop)
    frames = frames - frames.mean(axis=1, keepdims=True)
    nfft = 1 << (n + w).bit_length()
    # sum_j x[j] x[j + lag] over j < w, for every lag: one cross-correlation per frame by FFT
    cross = np.fft.irfft(np.fft.rfft(frames, nfft, axis=1) * np.conj(np.fft.rfft(frames[:, :w], nfft, axis=1)),
                         nfft, axis=1)[:, :hi + 2]
    c = np.concatenate([np.zeros((len(frames), 1)), np.cumsum(frames**2, axis=1)], axis=1)
    lags = np.arange(hi + 2)
    energy = c[:, w:w + 1] - c[:, :1]
    d = np.maximum(energy + (c[:, lags + w] - c[:, lags]) - 2 * cross, 0.0)
    d[:, 0] = 0.0
    running = np.cumsum(d, axis=1)
    dn = np.ones_like(d)
    dn[:, 1:] = d[:, 1:] * lags[1:] / np.maximum(running[:, 1:], 1e-20)
    frame_e = energy[:, 0]
    loud = 10 * np.log10(np.maximum(frame_e, 1e-20) / max(frame_e.max(), 1e-20)) > SOUNDING_DB
    seg = dn[:, lo:hi + 1]
    is_dip = (seg[:, 1:-1] < seg[:, :-2]) & (seg[:, 1:-1] <= seg[:, 2:])
    pick = _best_path(seg, is_dip, loud, lo)
    f0 = np.full(len(frames), np.nan)
    peak = np.zeros(len(frames))
    for i, k in pick.items():
        a, b, cc = seg[i, k - 1], seg[i, k], seg[i, k + 1]
        den = a - 2 * b + cc
        shift = 0.5 * (a - cc) / den if den > 0 else 0.0
        peak[i] = float(np.clip(1.0 - (b - 0.25 * (a - cc) * shift), 0.0, 0.999))
        if peak[i] >= VOICED_R:
            f0[i] = fs / (lo + k + shift)
    times = (np.arange(len(frames)) * hop + n / 2) / fs
    return times, f0, peak


def _best_path(seg: np.ndarray, is_dip: np.ndarray, loud: np.ndarray, lo: int) -> dict[int, int]:
    """Per loud frame, the lag index (into `seg`) of its chosen dip: the path through every run of
    consecutive loud frames that minimises the dips' depths d' plus OCTAVE_COST per octave of
    lag (shorter lags favoured: a rough voice's subharmonic dip is barely deeper than the
    period's) plus JUMP_COST per octave between neighbouring frames (a contour does not jump an
    octave in 10 ms; a vowel whose F1 sits at 2 F0 makes the half period dip as deep for a few
    frames). Viterbi over each frame's YIN_CANDIDATES shortest-lag dips within YIN_ELIGIBLE of its
    deepest (a periodic frame dips at every multiple of its period: the period must be among them)."""
    pick: dict[int, int] = {}
    cands: list[np.ndarray] = []
    frames: list[int] = []

    def flush() -> None:
        if not frames:
            return
        lags = [np.log2(lo + c) for c in cands]
        local = [seg[f, c] + OCTAVE_COST * lg for f, c, lg in zip(frames, cands, lags)]
        cost, back = local[0], []
        for j in range(1, len(frames)):
            total = cost[None, :] + JUMP_COST * np.abs(lags[j][:, None] - lags[j - 1][None, :])
            back.append(np.argmin(total, axis=1))
            cost = local[j] + total.min(axis=1)
        k = int(np.argmin(cost))
        for j in range(len(frames) - 1, -1, -1):
            pick[frames[j]] = int(cands[j][k])
            if j:
                k = int(back[j - 1][k])
        frames.clear()
        cands.clear()

    for i in range(len(seg)):
        c = np.flatnonzero(is_dip[i]) + 1 if loud[i] else np.array([], int)
        if len(c) == 0:
            flush()
            continue
        frames.append(i)
        cands.append(c[seg[i, c] <= seg[i, c].min() + YIN_ELIGIBLE][:YIN_CANDIDATES])
    flush()
    return pick


def spread(f0: np.ndarray) -> float:
    v = f0[np.isfinite(f0)]
    return float(np.percentile(v, 95) / np.percentile(v, 5)) if len(v) else float("nan")


def spectral_centroid(x: np.ndarray, fs: float) -> float:
    """Centroid of the whole file's average amplitude spectrum (Welch, 2048-point Hann), 50 Hz-8 kHz."""
    from scipy import signal

    f, p = signal.welch(np.asarray(x, np.float64), fs, nperseg=min(2048, len(x)))
    keep = (f >= 50.0) & (f <= min(fs / 2, CENTROID_MAX_HZ))
    a = np.sqrt(p[keep])
    return float(np.sum(f[keep] * a) / max(np.sum(a), 1e-30))


def pitch_marks(x: np.ndarray, fs: float, times: np.ndarray,
                f0: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per voiced run of `f0`: glottal marks (sample positions, sub-sample) one period apart and
    each period (samples): from each mark, the lag in 0.8..1.2 local periods that best correlates
    the cycle with the next one."""
    runs: list[tuple[np.ndarray, np.ndarray]] = []
    voiced = np.isfinite(f0)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], voiced.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a < 3:
            continue
        start, end = (times[a] - F0_FRAME_S / 2) * fs, (times[b - 1] + F0_FRAME_S / 2) * fs
        T0 = fs / f0[a]
        m = start + float(np.argmax(x[int(start):int(start + T0) + 1]))  # a peak: a stable phase
        marks, periods = [], []
        while True:
            T = fs / float(np.interp(m / fs, times[a:b], f0[a:b]))
            lags = np.arange(int(0.8 * T), int(1.2 * T) + 2)
            i0, L = int(m), int(T)
            if m + lags[-1] + L + 1 >= min(end, len(x)):
                break
            ref = x[i0:i0 + L]
            segs = x[i0 + lags[:, None] + np.arange(L)[None, :]]
            c = segs @ ref / np.maximum(np.sqrt(np.sum(segs**2, axis=1) * np.dot(ref, ref)), 1e-20)
            k = int(np.argmax(c[1:-1])) + 1
            den = c[k - 1] - 2 * c[k] + c[k + 1]
            lag = lags[k] + (float(np.clip(0.5 * (c[k - 1] - c[k + 1]) / den, -0.5, 0.5)) if den < 0 else 0.0)
            marks.append(m)
            periods.append(lag)
            m += lag
        if len(marks) >= 3:
            runs.append((np.array(marks), np.array(periods)))
    return runs


def cycles(x: np.ndarray, fs: float, times: np.ndarray, f0: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per voiced run: (periods s, cycle RMS) cycle by cycle."""
    out = []
    for marks, periods in pitch_marks(x, fs, times, f0):
        amps = np.array([np.sqrt(np.mean(x[int(m):int(m + p)] ** 2)) for m, p in zip(marks, periods)])
        out.append((periods / fs, amps))
    return out


def _local_perturbation(runs: list[np.ndarray]) -> float:
    diffs = np.concatenate([np.abs(np.diff(r)) for r in runs]) if runs else np.array([])
    values = np.concatenate(runs) if runs else np.array([])
    return float(diffs.mean() / values.mean()) if len(diffs) else float("nan")


def jitter_shimmer(x: np.ndarray, fs: float, times: np.ndarray, f0: np.ndarray) -> tuple[float, float]:
    runs = cycles(x, fs, times, f0)
    return _local_perturbation([p for p, _ in runs]), _local_perturbation([a for _, a in runs])


def hnr_db(peak: np.ndarray, f0: np.ndarray) -> float:
    r = peak[np.isfinite(f0)]
    return float(np.median(10 * np.log10(r / (1 - r)))) if len(r) else float("nan")


def measure(x: np.ndarray, fs: float) -> VoiceMeasures:
    """Every measure of one track (`x` mono at `fs`; analysed at 48 kHz)."""
    y = to_analysis_rate(x, fs) if fs != ANALYSIS_RATE else np.asarray(x, np.float64)
    fa = ANALYSIS_RATE
    env = envelope_db(y, fa)
    times, f0, peak = f0_track(y, fa)
    v = f0[np.isfinite(f0)]
    n_env = max(1, int(round(ENV_FRAME_S * fa)))
    rms = np.sqrt(np.mean(_frames(y, n_env, n_env) ** 2, axis=1))
    jit, shim = jitter_shimmer(y, fa, times, f0)
    sounding = times_sounding(y, fa)
    return VoiceMeasures(
        duration_s=len(x) / fs,
        f0_median_hz=float(np.median(v)) if len(v) else float("nan"),
        f0_spread=spread(f0),
        centroid_hz=spectral_centroid(y, fa),
        envelope_spread_db=envelope_spread_db(env),
        onset_s=onset_s(env),
        voiced_fraction=float(len(v) / max(1, sounding)),
        jitter=jit,
        shimmer=shim,
        hnr_db=hnr_db(peak, f0),
        rms_dbfs=float(20 * np.log10(np.sqrt(np.mean(rms[env > SOUNDING_DB] ** 2)))),
    )


def times_sounding(x: np.ndarray, fs: float) -> int:
    """Number of F0 frames within 30 dB of the loudest (the voiced fraction's denominator)."""
    frames = _frames(x, int(F0_FRAME_S * fs), int(HOP_S * fs))
    e = np.mean(frames**2, axis=1)
    return int(np.sum(10 * np.log10(np.maximum(e, 1e-20) / max(e.max(), 1e-20)) > SOUNDING_DB))


FORMANT_RATE = 8_000  # the fit covers 0-4 kHz: F1, F2 and F3, so F3 does not pull F2
FORMANT_ORDER = 8  # four pole pairs in 0-4 kHz (10 or more overfit the sparse harmonics of a high voice)
FORMANT_PERIODS = 3.0  # the harmonic analysis window, in periods along the F0 contour
FORMANT_WINDOW_S, FORMANT_HOP_S = 0.2, 0.05  # pooled frames per fit: a glide samples the envelope densely
FORMANT_ITERATIONS = 40  # all-pole fit passes: slow to settle on a few windows (20 left some 8 % off)
FORMANT_LOUD_DB = 25.0  # frames within this of the loudest
FORMANT_MAX_BW = 600.0  # Hz: a wider pole is spectral tilt, not a formant (a breathy F2 fits 500 Hz wide)


class Harmonics(NamedTuple):
    """Per voiced frame: its time (s), F0 (Hz) and the power of its harmonics 1..K (K F0 < 4 kHz)."""

    times: np.ndarray
    f0: np.ndarray
    power: list[np.ndarray]


def harmonics(x: np.ndarray, fs: float) -> Harmonics:
    """Harmonic powers of every loud voiced 10 ms frame, read along the F0 contour: the sound's
    phase is the integral of its F0 track; a Hann window of FORMANT_PERIODS periods of that phase
    around the frame; harmonic k is the windowed sum against exp(-2 pi i k phase). In the phase
    domain the window spans a whole number of periods, so its transform is zero at every other
    harmonic: no leakage between them, and a gliding F0 does not smear the upper harmonics."""
    from robopatient.audio.variants import resample

    rate = 2 * FORMANT_RATE  # twice the fit's band: F0 and the harmonics up to 4 kHz
    y = resample(np.asarray(x, np.float32), fs, rate).astype(np.float64)
    times, f0, _ = f0_track(y, rate)
    ok = np.isfinite(f0)
    if ok.sum() < 2:
        return Harmonics(np.zeros(0), np.zeros(0), [])
    f0_n = np.interp(np.arange(len(y)) / rate, times[ok], f0[ok])
    phase = np.cumsum(f0_n) / rate
    half = FORMANT_PERIODS / 2
    out_t, out_f, out_p, energy = [], [], [], []
    for t, f in zip(times[ok], f0[ok]):
        c = phase[min(int(t * rate), len(y) - 1)]
        lo, hi = np.searchsorted(phase, c - half), np.searchsorted(phase, c + half)
        if lo == 0 or hi >= len(y):
            continue  # the window would run off the sound
        u = phase[lo:hi] - c
        w = (0.5 + 0.5 * np.cos(np.pi * u / half)) * f0_n[lo:hi] / rate  # d(phase) per sample
        k = np.arange(1, int(FORMANT_RATE / 2 / f) + 1)
        spec = np.exp(-2j * np.pi * k[:, None] * u[None, :]) @ (w * y[lo:hi])
        out_t.append(t)
        out_f.append(f)
        out_p.append(np.abs(spec) ** 2)
        energy.append(np.sum(w * y[lo:hi] ** 2))
    e = np.array(energy)
    loud = 10 * np.log10(np.maximum(e, 1e-30) / max(e.max(initial=0.0), 1e-30)) > -FORMANT_LOUD_DB
    return Harmonics(np.array(out_t)[loud], np.array(out_f)[loud], [p for p, k in zip(out_p, loud) if k])


def all_pole_fit(f0: np.ndarray, power: Sequence[np.ndarray], order: int = FORMANT_ORDER) -> np.ndarray:
    """The all-pole model (a_0..a_order at FORMANT_RATE) that best fits the harmonic powers of
    several frames: discrete all-pole modelling (El-Jaroudi & Makhoul 1991), which minimises the
    Itakura-Saito distance at the harmonics' frequencies only, so the model runs through the
    harmonics rather than between them as LPC of the spectrum does (LPC of a 400 Hz voice
    follows its harmonics, not its formants); each frame has its own gain (the loudness moves),
    each harmonic weighs its spacing F0 (each frame weighs the same). The fixed point
    R a = h(a) of the paper, started from LPC of the same samples."""
    omega = np.concatenate([2 * np.pi * f * np.arange(1, len(p) + 1) / FORMANT_RATE for f, p in zip(f0, power)])
    p = np.concatenate(list(power))
    frame = np.repeat(np.arange(len(power)), [len(q) for q in power])
    w = np.repeat(np.asarray(f0, np.float64), [len(q) for q in power])
    w = w / w.sum()
    lags = np.arange(order + 1)
    cos, phasor = np.cos(omega[:, None] * lags), np.exp(-1j * omega[:, None] * lags)
    gain = np.bincount(frame, w * p) / np.bincount(frame, w)
    rhs = np.zeros(order + 1)
    rhs[0] = 1.0
    a = rhs
    for _ in range(FORMANT_ITERATIONS):
        a = linalg.solve_toeplitz((w * p / gain[frame]) @ cos, rhs)
        model = phasor @ a
        gain = np.bincount(frame, w * p * np.abs(model) ** 2) / np.bincount(frame, w)
        rhs = (w / model @ phasor).real  # h(-i): the model's impulse response seen at the harmonics
    return a / a[0]


def pole_formants(a: np.ndarray) -> tuple[float, float]:
    """F1, F2 (Hz): the two lowest poles of `a` narrower than FORMANT_MAX_BW above 150 Hz."""
    roots = np.roots(a)
    roots = roots[np.imag(roots) > 0]
    freqs = np.angle(roots) * FORMANT_RATE / (2 * np.pi)
    bws = -np.log(np.abs(roots)) * FORMANT_RATE / np.pi
    found = np.sort(freqs[(bws < FORMANT_MAX_BW) & (freqs > 150.0)])
    return (float(found[0]), float(found[1])) if len(found) >= 2 else (float("nan"), float("nan"))


def all_pole_track(x: np.ndarray, fs: float, hop_s: float = FORMANT_HOP_S) -> tuple[np.ndarray, np.ndarray]:
    """(times s, all-pole models a_0..a_order per row at FORMANT_RATE, NaN rows where too little
    is voiced): one `all_pole_fit` of the harmonics of the frames within FORMANT_WINDOW_S / 2
    of every `hop_s`."""
    h = harmonics(x, fs)
    times = np.arange(0.0, len(x) / fs + 1e-9, hop_s)
    out = np.full((len(times), FORMANT_ORDER + 1), np.nan)
    for i, t in enumerate(times):
        near = np.flatnonzero(np.abs(h.times - t) <= FORMANT_WINDOW_S / 2)
        if len(near) >= 3:
            out[i] = all_pole_fit(h.f0[near], [h.power[j] for j in near])
    return times, out


def formant_track(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(times s, F1 and F2 Hz per row, NaN where too little is voiced): the poles of `all_pole_track`."""
    times, models = all_pole_track(x, fs)
    out = np.full((len(times), 2), np.nan)
    for i, a in enumerate(models):
        if np.isfinite(a[0]):
            out[i] = pole_formants(a)
    return times, out


def formants(x: np.ndarray, fs: float) -> tuple[float, float]:
    """F1, F2 (Hz) of the whole sound: the median of its `formant_track`."""
    f = formant_track(x, fs)[1]
    f = f[np.isfinite(f[:, 0])]
    return (float(np.median(f[:, 0])), float(np.median(f[:, 1]))) if len(f) else (float("nan"), float("nan"))


def formant_ratio(reference: np.ndarray, rendered: np.ndarray, fs: float) -> tuple[float, float]:
    """F1 and F2 of `rendered` over those of `reference` at the same point of the sound (time
    scaled by the length ratio), median over the windows measured in both: a call's formants
    move, and the whole sound's F1 is then a blend that an all-pole fit splits differently at
    another F0."""
    tx, fx = formant_track(reference, fs)
    ty, fy = formant_track(rendered, fs)
    at = ty * len(reference) / len(rendered)
    ratio = fy / np.stack([np.interp(at, tx, fx[:, j], left=np.nan, right=np.nan) for j in range(2)], axis=1)
    ratio = ratio[np.all(np.isfinite(ratio), axis=1)]
    return (float(np.median(ratio[:, 0])), float(np.median(ratio[:, 1]))) if len(ratio) else (float("nan"),) * 2


def envelope_shift(reference: np.ndarray, shifted: np.ndarray, fs: float) -> float:
    """The factor by which `shifted`'s spectral envelope is stretched against `reference`'s: the
    frequency warp that best aligns their smoothed long-term log spectra (200 Hz-5 kHz).
    Robust where LPC formant picking is not (a 400 Hz voice): 1.0 = formants unmoved."""
    from scipy import signal

    def log_ltas(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, p = signal.welch(np.asarray(x, np.float64), fs, nperseg=2048)
        k = max(1, int(round(200.0 / (f[1] - f[0]))))  # smooth over ~200 Hz: the harmonics go
        return f, np.convolve(10 * np.log10(np.maximum(p, 1e-20)), np.ones(k) / k, mode="same")

    f, ref = log_ltas(reference)
    _, out = log_ltas(shifted)
    band = (f >= 200.0) & (f <= 5000.0)
    factors = np.geomspace(0.6, 1.6, 401)
    scores = [np.corrcoef(out[band], np.interp(f[band] / a, f, ref))[0, 1] for a in factors]
    return float(factors[int(np.argmax(scores))])


def f0_ratio(reference: np.ndarray, rendered: np.ndarray, fs: float) -> float:
    """The F0 of `rendered` over that of `reference` at the same point of the sound (its time
    scaled by the length ratio), median over the frames voiced in both. The ratio of the two
    tracks' medians is not used: on a contour spanning an octave it moves by a few percent when
    the voicing decision at one edge flips."""
    tx, fx, _ = f0_track(np.asarray(reference, np.float64), fs)
    ty, fy, _ = f0_track(np.asarray(rendered, np.float64), fs)
    ratio = fy / np.interp(ty * len(reference) / len(rendered), tx, fx)
    ratio = ratio[np.isfinite(ratio)]
    return float(np.median(ratio)) if len(ratio) else float("nan")
