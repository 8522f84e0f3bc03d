"""Variants: a track rendered at an amplitude level and a pitch factor, at the output rate.

The study's action is (amplitude level, pitch factor) for the current voice and track. The
discrete grid (amplitudes 1, 1/3, 1/9, 1/27 x pitches 0.7, 0.9, 1.1, 1.3) is indexed by
`VariantGrid`: ``index = track * (n_amp * n_pitch) + amplitude_index * n_pitch + pitch_index``.

Pitch modes:
- ``"resample"`` (the reference): played `pitch` times faster, so pitch and duration change
  together. One soxr conversion does it: the samples are read as if recorded at
  ``rate * pitch`` and converted to the output rate (duration / pitch, frequencies x pitch).
- ``"preserve-duration"``: the same resampling (so the pitch is exactly `pitch` times the
  original), then WSOLA time-scale modification (`wsola`, numpy) stretches it back to the
  track's duration: 30 ms Hann segments at 50 % overlap, each taken within +-10 ms of its
  nominal place where it best continues the previous one (waveform similarity), so the pitch
  periods line up and level and pitch are kept (Verhelst & Roelands, ICASSP 1993).
  Hand-written because the libraries checked do not fit: pedalboard (Rubber Band) and pytsmod
  are GPL-3 and pyrubberband needs the GPL rubberband program (the kiosk ships an MIT bundle);
  stftpitchshift (MIT)
  missed the pitch of a 105 Hz voice by up to 10 % at factor 0.7 and lost 15-35 % of the level;
  librosa (phase vocoder) pulls numba, llvmlite and scikit-learn into the bundle; audiotsm has
  had no release since 2017.
- ``"preserve-formants"``: the pitch changes by `pitch`, the duration and the formants stay (a
  pitch change does not make the voice sound like a smaller or larger person): the
  preserve-duration shift (exact pitch and duration), then, frame by frame (20 ms STFT frames,
  a quarter hop), each harmonic moved by the shift from f / pitch to f is given the original's
  envelope level at f instead of that at f / pitch: the gain |A(f / pitch)| / |A(f)| of the
  original's all-pole envelope (`measures.all_pole_track`: fitted to its harmonics, pooled over
  0.2 s, so it holds at a high F0), limited to +-20 dB. An earlier version replaced the shifted
  sound's "true envelope" (cepstral, liftered at 3/4 period) by the original's: on a 300-650 Hz
  voice that envelope is too coarse, and F1 moved 4-7 % with the pitch. Hand-written because
  the libraries do not fit: WORLD through
  pyworld measured 0.17 s to analyse a 1 s track and 0.04 s per synthesis (about 4 s for 12
  tracks x 4 pitches against the player's 2 s render budget) and had no Linux wheel on this
  index; `psola` has had one release (0.0.1, 2021). Tried here first and dropped: TD-PSOLA
  (its pitch marks slip on a 400-900 Hz gliding voice: F0 up to 11 % off, F1 7 %) and an LPC
  residual shift (a high voice's envelope cannot be told from its harmonics by LPC).
Every variant ends with a 2 ms raised-cosine fade-in and fade-out, so a variant starting or
ending never clicks, and the player plays exactly what was rendered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple, Sequence

import numpy as np
from scipy import fft as sfft

PitchMode = Literal["resample", "preserve-duration", "preserve-formants"]
PITCH_MODES: tuple[str, ...] = ("resample", "preserve-duration", "preserve-formants")
DECLICK_S = 0.002
PITCH_RANGE = (0.25, 4.0)  # outside this a voice is no longer a voice; reject early
WSOLA_FRAME_S = 0.03  # segments of >= 2 periods of a 70 Hz voice (a male voice at pitch 0.7)
WSOLA_TOLERANCE_S = 0.01  # search +-10 ms: more than half the longest period
WSOLA_COARSE = 4  # the search's first pass at a quarter of the rate (12 kHz: the voice's band)
ENVELOPE_FRAME_S = 0.02  # STFT frames of the formant correction
ENVELOPE_HOP_S = 0.1  # the model every 0.1 s, interpolated (0.05: same medians, 0.7 s slower for the bank)
ENVELOPE_OVERLAP = 4  # frames overlapping any one sample (2 moved F2 of a 120 Hz vowel at x0.7 by 5 %)
ENVELOPE_MAX_GAIN = 2.3  # nepers (20 dB): a valley is not amplified into noise (40 dB: a 1.6 peak in a 0.4 call)


class VariantKey(NamedTuple):
    """What a variant is: track index in the voice, linear amplitude, pitch factor."""

    track: int
    amplitude: float
    pitch: float


@dataclass(frozen=True)
class VariantGrid:
    """The discrete action grid and its flat index scheme."""

    amplitudes: tuple[float, ...]
    pitches: tuple[float, ...]
    tracks: int = 3

    @property
    def per_track(self) -> int:
        return len(self.amplitudes) * len(self.pitches)

    @property
    def size(self) -> int:
        return self.tracks * self.per_track

    def index(self, track: int, amplitude_index: int, pitch_index: int) -> int:
        if not (0 <= track < self.tracks and 0 <= amplitude_index < len(self.amplitudes)
                and 0 <= pitch_index < len(self.pitches)):
            raise IndexError(f"variant (track {track}, amplitude #{amplitude_index}, pitch "
                             f"#{pitch_index}) is outside the grid {self.tracks} x "
                             f"{len(self.amplitudes)} x {len(self.pitches)}")
        return track * self.per_track + amplitude_index * len(self.pitches) + pitch_index

    def key(self, index: int) -> VariantKey:
        if not 0 <= index < self.size:
            raise IndexError(f"variant index {index} is outside 0..{self.size - 1}")
        track, rest = divmod(index, self.per_track)
        a, p = divmod(rest, len(self.pitches))
        return VariantKey(track, self.amplitudes[a], self.pitches[p])

    def keys(self) -> list[VariantKey]:
        return [self.key(i) for i in range(self.size)]

    def find(self, track: int, amplitude: float, pitch: float, rel_tol: float = 1e-4) -> int | None:
        """The grid index of (track, amplitude, pitch) if both values are on the grid, else None."""
        a = _position(self.amplitudes, amplitude, rel_tol)
        p = _position(self.pitches, pitch, rel_tol)
        if a is None or p is None or not 0 <= track < self.tracks:
            return None
        return self.index(track, a, p)


def _position(values: Sequence[float], x: float, rel_tol: float) -> int | None:
    for i, v in enumerate(values):
        if math.isclose(v, x, rel_tol=rel_tol):
            return i
    return None


def check_pitch(pitch: float) -> None:
    if not (PITCH_RANGE[0] <= pitch <= PITCH_RANGE[1]) or not math.isfinite(pitch):
        raise ValueError(f"pitch factor {pitch} is outside {PITCH_RANGE[0]}..{PITCH_RANGE[1]}")


def check_amplitude(amplitude: float) -> None:
    if not (0.0 <= amplitude <= 1.0) or not math.isfinite(amplitude):
        raise ValueError(f"amplitude {amplitude} is outside 0..1")


def resample(x: np.ndarray, in_rate: float, out_rate: float) -> np.ndarray:
    """Band-limited sample-rate conversion (soxr, 'HQ'); float32 out."""
    import soxr  # libsoxr: arbitrary (also irrational) ratios, used by many audio tools

    if in_rate == out_rate:
        return x.astype(np.float32, copy=True)
    return soxr.resample(x.astype(np.float32, copy=False), in_rate, out_rate, quality="HQ")


def pitch_resample(x: np.ndarray, rate: float, pitch: float, out_rate: float) -> np.ndarray:
    """The reference: play `pitch` times faster (duration / pitch)."""
    check_pitch(pitch)
    return resample(x, rate * pitch, out_rate)


def wsola(x: np.ndarray, stretch: float, frame: int, tolerance: int) -> np.ndarray:
    """Time-stretch `x` to round(len(x) * stretch) samples, keeping its pitch (WSOLA)."""
    hs = frame // 2  # synthesis hop: Hann windows at 50 % overlap sum to 1
    ha = hs / stretch  # analysis hop
    out_len = int(round(len(x) * stretch))
    win = (0.5 - 0.5 * np.cos(2 * np.pi * np.arange(frame) / frame)).astype(np.float32)
    n_frames = out_len // hs + 2
    t = tolerance
    # Padding: `pos` may reach -t at the start and the search runs past the end.
    xp = np.concatenate([np.zeros(t), x.astype(np.float32), np.zeros(frame + 2 * t + hs + int(ha) + 2, np.float32)])
    y = np.zeros(n_frames * hs + frame, np.float32)
    wsum = np.zeros_like(y)
    # The search runs on a copy at 1 / WSOLA_COARSE of the rate, then +-2 coarse samples around
    # its best lag at the full rate: a twentieth of the work of a full-rate search (np.correlate:
    # at these lengths faster than an FFT, whose call costs more than the sums).
    d = WSOLA_COARSE
    xd = resample(xp, d, 1)
    fd, td = frame // d, t // d
    prev = 0
    for k in range(n_frames):
        nominal = int(round(k * ha))
        if k == 0:
            pos = 0
        else:
            # The natural continuation of the previous segment, searched for near `nominal`.
            start = prev + hs + t
            c = np.correlate(xd[nominal // d:nominal // d + fd + 2 * td], xd[start // d:start // d + fd], "valid")
            guess = (nominal // d + int(np.argmax(c))) * d + start % d
            lo, hi = max(nominal, guess - 2 * d), min(nominal + 2 * t, guess + 2 * d)
            fine = np.correlate(xp[lo:hi + frame], xp[start:start + frame], "valid")
            pos = min(max(lo + int(np.argmax(fine)) - t, -t), len(x))
        y[k * hs:k * hs + frame] += xp[pos + t:pos + t + frame] * win
        wsum[k * hs:k * hs + frame] += win
        prev = pos
    y, wsum = y[:out_len], wsum[:out_len]
    return np.where(wsum > 1e-3, y / np.maximum(wsum, 1e-3), 0.0)


def pitch_preserve_duration(x: np.ndarray, rate: float, pitch: float, out_rate: float) -> np.ndarray:
    """Shift pitch by `pitch`, keep the duration: resample (pitch), then WSOLA (duration)."""
    check_pitch(pitch)
    length = int(round(len(x) * out_rate / rate))  # the track's duration at out_rate
    y = pitch_resample(x, rate, pitch, out_rate)
    if pitch != 1.0:
        y = wsola(y, length / len(y), int(WSOLA_FRAME_S * out_rate), int(WSOLA_TOLERANCE_S * out_rate))
    out = np.zeros(length, np.float32)
    out[:min(length, len(y))] = y[:length]
    return out


def _stft(x: np.ndarray, n: int) -> np.ndarray:
    """Hann frames of `n` every n / ENVELOPE_OVERLAP (x padded by n at both ends), one rfft per frame (rows)."""
    hop = n // ENVELOPE_OVERLAP
    xp = np.concatenate([np.zeros(n, np.float32), x.astype(np.float32), np.zeros(n + hop, np.float32)])
    count = (len(x) + n) // hop + 1
    frames = np.lib.stride_tricks.sliding_window_view(xp, n)[::hop][:count]
    return sfft.rfft(frames * _window(n), axis=1, workers=1)


def _window(n: int) -> np.ndarray:
    return np.hanning(n + 2)[1:-1].astype(np.float32)


def _istft(spec: np.ndarray, n: int, length: int) -> np.ndarray:
    """Weighted overlap-add inverse of `_stft` (the same window again, divided by its square sum)."""
    hop = n // ENVELOPE_OVERLAP
    win = _window(n)
    frames = sfft.irfft(spec, n, axis=1, workers=1) * win
    # overlap-add in hop-long blocks: frame k's j-th block lands on block k + j
    blocks = np.zeros((len(spec) + ENVELOPE_OVERLAP - 1, hop), np.float32)
    shaped = frames.reshape(len(spec), ENVELOPE_OVERLAP, hop)
    norm = np.zeros_like(blocks)
    for j in range(ENVELOPE_OVERLAP):
        blocks[j:j + len(spec)] += shaped[:, j]
        norm[j:j + len(spec)] += (win**2).reshape(ENVELOPE_OVERLAP, hop)[j]
    return (blocks.ravel() / np.maximum(norm.ravel(), 1e-9))[n:n + length]


class Envelope(NamedTuple):
    """A track's formant analysis, shared by its pitches: `measures.all_pole_track` (window
    times s, all-pole models per row, NaN where unvoiced)."""

    times: np.ndarray
    models: np.ndarray


def analyse_envelope(xs: np.ndarray, rate: float) -> Envelope:
    from robopatient.audio.measures import all_pole_track

    return Envelope(*all_pole_track(xs, rate, ENVELOPE_HOP_S))


def envelope_gain(env: Envelope, pitch: float, n: int, rate: float, frames: int) -> np.ndarray:
    """Per `_stft` frame (rows) and bin: the log amplitude gain that moves a harmonic at f, put
    there by the shift from f / pitch, from the envelope's level at f / pitch to its level at f:
    log |A(f / pitch)| - log |A(f)| of the all-pole model around the frame (interpolated between
    the analysis windows; 0 where unvoiced). The model covers 0..FORMANT_RATE / 2 (F1-F3):
    above, the gain there fades to 0 over a quarter of that (a model's edge is no envelope:
    held, it lifted a call's 4-5 kHz by 24 dB)."""
    from robopatient.audio.measures import FORMANT_RATE

    nyq = FORMANT_RATE / 2
    f = np.minimum(np.arange(n // 2 + 1) * rate / n, nyq)
    fade = np.clip(5.0 - 4.0 * np.arange(n // 2 + 1) * rate / n / nyq, 0.0, 1.0)
    lags = np.arange(env.models.shape[1])

    def log_abs_a(freqs: np.ndarray) -> np.ndarray:
        phasor = np.exp(-2j * np.pi * np.minimum(freqs, nyq)[:, None] / FORMANT_RATE * lags)
        return np.log(np.maximum(np.abs(np.nan_to_num(env.models) @ phasor.T), 1e-9))

    voiced = np.isfinite(env.models[:, 0])[:, None]
    per_window = np.where(voiced, (log_abs_a(f / pitch) - log_abs_a(f)) * fade, 0.0)
    centres = (np.arange(frames) * (n // ENVELOPE_OVERLAP) - n / 2) / rate
    pos = np.clip(np.interp(centres, env.times, np.arange(len(env.times))), 0, len(env.times) - 1)
    i = np.minimum(pos.astype(int), len(env.times) - 2) if len(env.times) > 1 else np.zeros(frames, int)
    frac = (pos - i)[:, None] if len(env.times) > 1 else np.zeros((frames, 1))
    j = np.minimum(i + 1, len(env.times) - 1)
    return (per_window[i] * (1 - frac) + per_window[j] * frac).astype(np.float32)


def pitch_preserve_formants(x: np.ndarray, rate: float, pitch: float, out_rate: float,
                            envelope: Envelope | None = None) -> np.ndarray:
    """Shift pitch by `pitch`, keep the duration and the formants (see the module doc).
    `envelope`: `analyse_envelope` of the track at `out_rate`, when several pitches share it."""
    check_pitch(pitch)
    xs = resample(x, rate, out_rate).astype(np.float64)
    if pitch == 1.0:
        return xs.astype(np.float32)
    env = analyse_envelope(xs, out_rate) if envelope is None else envelope
    n = int(ENVELOPE_FRAME_S * out_rate)
    spec = _stft(pitch_preserve_duration(x, rate, pitch, out_rate).astype(np.float64), n)
    gain = np.exp(np.clip(envelope_gain(env, pitch, n, out_rate, len(spec)), -ENVELOPE_MAX_GAIN, ENVELOPE_MAX_GAIN))
    out = _istft(spec * gain, n, len(xs))
    # One gain per track restores the original level, as the other modes keep it.
    return (out * (np.sqrt(np.mean(xs**2)) / max(np.sqrt(np.mean(out**2)), 1e-12))).astype(np.float32)


def declick(y: np.ndarray, rate: float) -> np.ndarray:
    """Raised-cosine fade-in and fade-out of DECLICK_S, in place; returns y."""
    n = min(len(y) // 2, max(1, int(DECLICK_S * rate)))
    ramp = (0.5 - 0.5 * np.cos(np.pi * (np.arange(n) + 1) / (n + 1))).astype(np.float32)
    y[:n] *= ramp
    y[len(y) - n:] *= ramp[::-1]
    return y


def render_pitches(x: np.ndarray, rate: float, pitches: Sequence[float], out_rate: float,
                   mode: PitchMode) -> list[np.ndarray]:
    """The track at each of `pitches`, at `out_rate`, amplitude 1, declicked (the formant
    envelope, for preserve-formants, is analysed once for all of them)."""
    if mode == "resample":
        ys = [pitch_resample(x, rate, p, out_rate) for p in pitches]
    elif mode == "preserve-duration":
        ys = [pitch_preserve_duration(x, rate, p, out_rate) for p in pitches]
    elif mode == "preserve-formants":
        env = analyse_envelope(resample(x, rate, out_rate).astype(np.float64), out_rate)
        ys = [pitch_preserve_formants(x, rate, p, out_rate, env) for p in pitches]
    else:
        raise ValueError(f"pitch mode {mode!r} is not one of {', '.join(PITCH_MODES)}")
    return [declick(np.ascontiguousarray(y, dtype=np.float32), out_rate) for y in ys]


def render_variant(x: np.ndarray, rate: float, amplitude: float, pitch: float, out_rate: float,
                   mode: PitchMode = "resample") -> np.ndarray:
    """One variant (also for continuous actions): float32 at `out_rate`."""
    check_amplitude(amplitude)
    y = render_pitches(x, rate, [pitch], out_rate, mode)[0]
    y *= np.float32(amplitude)
    return y


def render_grid(tracks: Sequence[tuple[np.ndarray, float]], grid: VariantGrid, out_rate: float,
                mode: PitchMode = "resample") -> list[np.ndarray]:
    """Every grid variant of the given (samples, rate) tracks, in index order.

    The pitch processing runs once per (track, pitch); amplitudes are products of those."""
    if len(tracks) != grid.tracks:
        raise ValueError(f"the grid has {grid.tracks} tracks, the voice has {len(tracks)}")
    for a in grid.amplitudes:
        check_amplitude(a)
    out: list[np.ndarray] = [np.empty(0, np.float32)] * grid.size
    for t, (x, rate) in enumerate(tracks):
        for p, base in enumerate(render_pitches(x, rate, grid.pitches, out_rate, mode)):
            for a, amplitude in enumerate(grid.amplitudes):
                out[grid.index(t, a, p)] = base * np.float32(amplitude)
    return out
