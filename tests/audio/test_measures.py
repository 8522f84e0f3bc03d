"""The listening-proxy measures on synthetic signals whose F0, centroid, envelope and perturbations are known."""

from __future__ import annotations

import numpy as np
import pytest

from robopatient.audio import measures as M

FS = 48_000


def _pulses(periods_s: np.ndarray, amps: np.ndarray | None = None, fs: int = FS) -> np.ndarray:
    """A glottal-like pulse train: one decaying 1.2 kHz burst per period (a formant ringing)."""
    starts = np.concatenate([[0.0], np.cumsum(periods_s)])
    x = np.zeros(int(starts[-1] * fs) + fs // 50)
    t = np.arange(int(0.004 * fs)) / fs
    burst = np.exp(-t / 0.0012) * np.cos(2 * np.pi * 1200 * t) + 0.5 * np.exp(-t / 0.002) * np.cos(2 * np.pi * 400 * t)
    amps = np.ones(len(periods_s)) if amps is None else amps
    for s, a in zip(starts[:-1], amps):
        i = int(round(s * fs))
        x[i:i + len(burst)] += a * burst[:len(x) - i]
    return x


def _tone(freq, seconds=1.0, fs=FS):
    return np.sin(2 * np.pi * freq * np.arange(int(seconds * fs)) / fs)


@pytest.mark.parametrize("f0", [110.0, 250.0, 440.0, 800.0])
def test_f0_of_a_steady_voice(f0):
    x = _pulses(np.full(int(f0), 1 / f0))
    _, track, r = M.f0_track(x, FS)
    v = track[np.isfinite(track)]
    assert len(v) > 0.8 * len(track)
    assert np.median(v) == pytest.approx(f0, rel=0.005)
    assert M.spread(track) == pytest.approx(1.0, abs=0.02)


def test_f0_spread_of_a_glide():
    """F0 rising linearly 200 -> 400 Hz: the 95th/5th percentiles are 390 and 210 Hz."""
    f = np.linspace(200, 400, 400)
    x = _pulses(1 / f)
    _, track, _ = M.f0_track(x, FS)
    assert M.spread(track) == pytest.approx(390 / 210, rel=0.05)


def test_noise_is_unvoiced():
    x = np.random.default_rng(1).standard_normal(FS)
    _, track, _ = M.f0_track(x, FS)
    assert np.mean(np.isfinite(track)) < 0.1


def test_centroid_of_tones():
    assert M.spectral_centroid(_tone(1000.0), FS) == pytest.approx(1000.0, rel=0.02)
    two = _tone(500.0) + _tone(3500.0)  # equal amplitudes: the centroid is midway
    assert M.spectral_centroid(two, FS) == pytest.approx(2000.0, rel=0.03)
    assert M.spectral_centroid(_tone(500.0) + _tone(12000.0), FS) == pytest.approx(500.0, rel=0.03)  # above 8 kHz: out


def test_envelope_spread_and_onset():
    """A 100 ms linear-in-dB rise from -40 dB, then a 24 dB linear-in-dB fall over 0.9 s."""
    t = np.arange(FS) / FS
    db = np.where(t < 0.1, -40 + 400 * t, -24 * (t - 0.1) / 0.9)
    x = 10 ** (db / 20) * _tone(300.0)
    env = M.envelope_db(x, FS)
    assert M.onset_s(env) == pytest.approx(0.1 - 0.025 - 0.0075, abs=0.012)  # from -30 dB to -3 dB
    # above -30 dB: the rise's 25 ms (-30..0 dB) and the fall (0..-24 dB): sd of that mixture
    expected = np.std(np.concatenate([np.linspace(-30, 0, 25), np.linspace(0, -24, 900)]))
    assert M.envelope_spread_db(env) == pytest.approx(expected, abs=0.3)


def test_jitter_and_shimmer_of_perturbed_cycles():
    """Random period (1 %) and amplitude (8 %) perturbations: the local measures are what the
    generated sequences give, mean |difference of neighbours| / mean."""
    rng = np.random.default_rng(3)
    n = 250
    periods = 0.005 * (1 + 0.01 * rng.standard_normal(n))
    amps = 1 + 0.08 * rng.standard_normal(n)
    x = _pulses(periods, amps)
    times, f0, _ = M.f0_track(x, FS)
    jit, shim = M.jitter_shimmer(x, FS, times, f0)
    assert jit == pytest.approx(np.mean(np.abs(np.diff(periods))) / periods.mean(), rel=0.15)
    assert shim == pytest.approx(np.mean(np.abs(np.diff(amps))) / amps.mean(), rel=0.2)
    steady = _pulses(np.full(n, 0.005))
    t2, f2, _ = M.f0_track(steady, FS)
    j2, s2 = M.jitter_shimmer(steady, FS, t2, f2)
    assert j2 < 0.003 and s2 < 0.01


def test_hnr_follows_the_noise_level():
    rng = np.random.default_rng(0)
    x = _pulses(np.full(200, 1 / 200))
    x /= np.sqrt(np.mean(x**2))
    hnr = []
    for snr_db in (20.0, 10.0, 0.0):
        y = x + 10 ** (-snr_db / 20) * rng.standard_normal(len(x))
        _, f0, peak = M.f0_track(y, FS)
        hnr.append(M.hnr_db(peak, f0))
    assert hnr[0] > hnr[1] > hnr[2]
    assert hnr[1] == pytest.approx(10.0, abs=3.0)


def _vowel(f0: float, formants, bws, move: float) -> np.ndarray:
    """Equal harmonics of an F0 contour (f0 x (1 + move sin), 1.5 cycles in 1 s) through a source
    tilt and fixed Klatt resonators: a vowel whose spectral envelope does not depend on F0."""
    from scipy import signal

    from robopatient.audio.synth import _resonator

    n = FS
    f0t = f0 * (1 + move * np.sin(2 * np.pi * 1.5 * np.arange(n) / n))
    phase = np.cumsum(f0t) / FS
    x = sum(np.where(k * f0t < 0.45 * FS, np.cos(2 * np.pi * k * phase), 0.0)
            for k in range(1, int(0.45 * FS / f0t.min()) + 1))
    x = signal.lfilter([1.0], [1.0, -0.9], x)
    blocks = -(-n // int(0.005 * FS))
    for f, b in zip(formants, bws):
        x = _resonator(x, np.full(blocks, f), np.full(blocks, b), FS)
    return 0.1 * x / np.std(x)


VOWELS = [("male", "a"), ("male", "@"), ("female", "a"), ("female", "ae")]


@pytest.mark.parametrize("f0", [100.0, 200.0, 300.0, 400.0, 500.0])
def test_formants_of_a_moving_voice(f0):
    """F0 moving +-25 % (a call's contour): F1 and F2 within 3.5 % at every F0 up to 500 Hz.
    LPC of the long-term spectrum (the former measure) read these 400-500 Hz vowels up to 9.5 %
    (F1) and 50 % (F2) off: a 500 Hz voice's harmonics are 500 Hz apart, LPC follows them."""
    from robopatient.audio.synth import FORMANTS

    for voice, vowel in VOWELS:
        nominal, bws = FORMANTS[(voice, vowel)]
        f1, f2 = M.formants(_vowel(f0, nominal, bws, 0.25), FS)
        assert f1 == pytest.approx(nominal[0], rel=0.035), (voice, vowel)
        assert f2 == pytest.approx(nominal[1], rel=0.035), (voice, vowel)


@pytest.mark.parametrize("f0", [100.0, 200.0])
def test_formants_of_a_steady_low_voice(f0):
    """A steady F0 samples the envelope only at its harmonics: within 2 % up to 200 Hz (at 300 Hz
    up to 6.4 %, at 400-500 Hz an F1 between two harmonics is not determined: up to 30 %)."""
    from robopatient.audio.synth import FORMANTS

    for voice, vowel in VOWELS:
        nominal, bws = FORMANTS[(voice, vowel)]
        f1, f2 = M.formants(_vowel(f0, nominal, bws, 0.0), FS)
        assert f1 == pytest.approx(nominal[0], rel=0.02) and f2 == pytest.approx(nominal[1], rel=0.02)


@pytest.mark.parametrize("pitch", [0.7, 1.3])
def test_formant_ratio_ignores_the_pitch(pitch):
    """The same vowel (female /ae/, F0 400 Hz +-25 %) at another F0: F1 and F2 ratios within 2.5 %."""
    from robopatient.audio.synth import FORMANTS

    nominal, bws = FORMANTS[("female", "ae")]
    r1, r2 = M.formant_ratio(_vowel(400.0, nominal, bws, 0.25), _vowel(400.0 * pitch, nominal, bws, 0.25), FS)
    assert r1 == pytest.approx(1.0, abs=0.025) and r2 == pytest.approx(1.0, abs=0.025)


def test_formants_and_envelope_shift_of_a_known_filter():
    from scipy import signal

    from robopatient.audio.cli_bench_voices import steady_vowel

    x = steady_vowel().astype(np.float64)  # Klatt resonators at F1 730, F2 1090 Hz
    f1, f2 = M.formants(x, FS)
    assert f1 == pytest.approx(730, rel=0.05) and f2 == pytest.approx(1090, rel=0.05)
    stretched = signal.resample_poly(x, 10, 13)  # read at 48 kHz: every frequency x 1.3
    assert M.envelope_shift(x, stretched, FS) == pytest.approx(1.3, rel=0.02)
    assert M.envelope_shift(x, x, FS) == pytest.approx(1.0, abs=0.005)
    r1, r2 = M.formant_ratio(x, stretched, FS)
    assert r1 == pytest.approx(1.3, rel=0.03) and r2 == pytest.approx(1.3, rel=0.03)  # the ratio can fail


def test_measure_of_a_whole_track():
    x = _pulses(np.full(300, 1 / 300)) * 0.1
    m = M.measure(x, FS)
    assert m.f0_median_hz == pytest.approx(300, rel=0.005)
    assert m.voiced_fraction > 0.9
    assert m.duration_s == pytest.approx(len(x) / FS)
    assert m.rms_dbfs < -20
