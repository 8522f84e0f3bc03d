"""Variant rendering: index scheme, amplitude levels, pitch modes, resampling quality, speed."""

from __future__ import annotations

import time

import numpy as np
import pytest

from robopatient.audio.bank import load_bank
from robopatient.audio.measures import f0_ratio
from robopatient.audio.variants import VariantGrid, VariantKey, declick, render_grid, render_variant, resample

AMPS = (1.0, 1 / 3, 1 / 9, 1 / 27)
PITCHES = (0.7, 0.9, 1.1, 1.3)
GRID = VariantGrid(AMPS, PITCHES, 3)


def _tone(freq: float, rate: int, seconds: float = 0.5, amp: float = 0.4) -> np.ndarray:
    t = np.arange(int(rate * seconds)) / rate
    return (amp * np.sin(2 * np.pi * freq * t)).astype(np.float32)


def _peak_freq(x: np.ndarray, rate: float) -> float:
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x)), n=1 << 18))
    return float(np.argmax(spec) * rate / (1 << 18))


def test_index_scheme_round_trips():
    assert GRID.size == 48 and GRID.per_track == 16
    seen = set()
    for t in range(3):
        for a in range(4):
            for p in range(4):
                i = GRID.index(t, a, p)
                assert GRID.key(i) == VariantKey(t, AMPS[a], PITCHES[p])
                seen.add(i)
    assert seen == set(range(48))
    assert GRID.index(1, 2, 3) == 1 * 16 + 2 * 4 + 3
    assert GRID.find(2, 0.333333, 1.1) == GRID.index(2, 1, 2)  # a TOML-rounded 1/3 still matches
    assert GRID.find(2, 0.5, 1.1) is None and GRID.find(0, 1.0, 1.0) is None
    with pytest.raises(IndexError, match="outside the grid"):
        GRID.index(3, 0, 0)
    with pytest.raises(IndexError, match="outside 0..47"):
        GRID.key(48)


@pytest.mark.parametrize("pitch", PITCHES)
def test_resample_mode_changes_pitch_and_duration(pitch):
    x = _tone(440.0, 96_000)
    y = render_variant(x, 96_000, 1.0, pitch, 48_000, "resample")
    assert len(y) == pytest.approx(len(x) / 2 / pitch, abs=2)
    assert _peak_freq(y, 48_000) == pytest.approx(440.0 * pitch, rel=2e-3)


@pytest.mark.parametrize("pitch", PITCHES)
def test_preserve_duration_mode_changes_pitch_only(pitch):
    x = _tone(300.0, 48_000, seconds=0.8)
    y = render_variant(x, 48_000, 1.0, pitch, 48_000, "preserve-duration")
    assert len(y) == len(x)
    assert _peak_freq(y, 48_000) == pytest.approx(300.0 * pitch, rel=2e-3)
    mid = slice(len(y) // 4, 3 * len(y) // 4)  # WSOLA keeps the level
    assert np.sqrt(np.mean(y[mid] ** 2)) == pytest.approx(np.sqrt(np.mean(x[mid] ** 2)), rel=0.02)


@pytest.mark.parametrize("voice", ["male", "female"])
def test_preserve_duration_on_the_voices(voice):
    """Every default track: same length, level kept; F0 x pitch within 2 % on each track (the
    mode resamples exactly; WSOLA places each segment up to 10 ms from its nominal time, so a
    frame-by-frame comparison on a fast contour reads up to ~1.5 % off)."""
    _check_mode_on_voice(voice, "preserve-duration", level_rel=0.08, f0_tol=0.02)


@pytest.mark.parametrize("voice", ["male", "female"])
def test_resample_on_the_voices_reads_exactly(voice):
    """The reference mode changes F0 by exactly the factor: the F0 measure reads it within 1 %
    on every track (what the other modes' bounds rest on)."""
    bank = load_bank()
    for pitch in PITCHES:
        for track in bank.tracks(voice):
            y = render_variant(track.samples, 48_000, 1.0, pitch, 48_000, "resample")
            assert f0_ratio(track.samples, y, 48_000) == pytest.approx(pitch, rel=0.01), (track.name, pitch)


def _check_mode_on_voice(voice: str, mode: str, level_rel: float, f0_tol: float) -> None:
    bank = load_bank()
    for pitch in PITCHES:
        for track in bank.tracks(voice):
            x = track.samples
            y = render_variant(x, 48_000, 1.0, pitch, 48_000, mode)  # type: ignore[arg-type]
            assert len(y) == len(x)
            assert np.sqrt(np.mean(y**2)) == pytest.approx(np.sqrt(np.mean(x**2)), rel=level_rel)
            assert f0_ratio(x, y, 48_000) == pytest.approx(pitch, rel=f0_tol), (track.name, pitch)


def test_resampler_is_band_limited():
    """A 30 kHz tone at 96 kHz has no place at 48 kHz: a proper resampler removes it
    (plain decimation would fold it to 18 kHz at full level)."""
    x = _tone(30_000.0, 96_000) + _tone(1_000.0, 96_000)
    y = resample(x, 96_000, 48_000)
    spec = np.abs(np.fft.rfft(y * np.hanning(len(y))))
    freqs = np.fft.rfftfreq(len(y), 1 / 48_000)
    alias = spec[np.abs(freqs - 18_000) < 200].max()
    wanted = spec[np.abs(freqs - 1_000) < 200].max()
    assert alias < wanted * 1e-3
    naive = x[::2]
    naive_spec = np.abs(np.fft.rfft(naive * np.hanning(len(naive))))
    assert naive_spec[np.abs(freqs - 18_000) < 200].max() > wanted * 0.5  # the test can fail


def test_amplitude_levels_are_exact():
    bank = load_bank()
    tracks = [(t.samples, t.samplerate) for t in bank.tracks("male")]
    grid = VariantGrid(AMPS, PITCHES, len(tracks))
    variants = render_grid(tracks, grid, 48_000)
    for t in range(len(tracks)):
        for p in range(4):
            full = variants[grid.index(t, 0, p)]
            for a in range(1, 4):
                v = variants[grid.index(t, a, p)]
                assert np.dot(v, full) / np.dot(full, full) == pytest.approx(AMPS[a], rel=1e-5)


def test_declick_fades_both_ends():
    y = declick(np.ones(1000, np.float32), 48_000)
    n = int(0.002 * 48_000)
    assert 0 < y[0] < 0.01 and 0 < y[-1] < 0.01
    assert np.all(np.diff(y[:n]) > 0) and y[n] == 1.0
    assert np.max(np.abs(np.diff(y))) < 0.02  # no step


def test_continuous_values_render():
    x = _tone(200.0, 48_000)
    y = render_variant(x, 48_000, 0.2, 1.17, 48_000)
    assert _peak_freq(y, 48_000) == pytest.approx(200.0 * 1.17, rel=2e-3)
    assert np.max(np.abs(y)) == pytest.approx(0.4 * 0.2, rel=0.02)


@pytest.mark.parametrize("amplitude,pitch,match", [
    (1.5, 1.0, "amplitude 1.5 is outside 0..1"), (-0.1, 1.0, "amplitude -0.1"),
    (1.0, 0.1, "pitch factor 0.1 is outside"), (1.0, float("nan"), "pitch factor nan")])
def test_bad_values_are_refused(amplitude, pitch, match):
    with pytest.raises(ValueError, match=match):
        render_variant(_tone(200.0, 48_000), 48_000, amplitude, pitch, 48_000)


def test_bad_mode_is_refused():
    with pytest.raises(ValueError, match="pitch mode 'fast'"):
        render_variant(_tone(200.0, 48_000), 48_000, 1.0, 1.0, 48_000, "fast")  # type: ignore[arg-type]


@pytest.mark.parametrize("mode", ["resample", "preserve-duration", "preserve-formants"])
@pytest.mark.realtime
def test_rendering_every_variant_is_fast(mode):
    """12 tracks x 16 variants; target < 2 s (generous bound here, the bench prints the time)."""
    bank = load_bank()
    t0 = time.perf_counter()
    for voice in bank.voices:
        grid = VariantGrid(AMPS, PITCHES, len(bank.tracks(voice)))
        out = render_grid([(t.samples, t.samplerate) for t in bank.tracks(voice)], grid, 48_000, mode)
        assert len(out) == len(bank.tracks(voice)) * 16 and all(v.dtype == np.float32 and len(v) > 0 for v in out)
    assert time.perf_counter() - t0 < 6.0


@pytest.mark.parametrize("pitch", PITCHES)
def test_preserve_formants_keeps_duration_and_formants(pitch):
    """A steady 120 Hz /a/: F0 x pitch within 3 %, the same length, F1 and F2 within 5 %
    (resampling moves them by the factor: the measure can fail)."""
    from robopatient.audio.cli_bench_voices import steady_vowel
    from robopatient.audio.measures import formants

    x = steady_vowel()
    y = render_variant(x, 48_000, 1.0, pitch, 48_000, "preserve-formants")
    assert len(y) == len(x)
    assert f0_ratio(x, y, 48_000) == pytest.approx(pitch, rel=0.03)
    (f1, f2), (g1, g2) = formants(x, 48_000), formants(y, 48_000)
    assert g1 == pytest.approx(f1, rel=0.05) and g2 == pytest.approx(f2, rel=0.05)
    r1 = formants(render_variant(x, 48_000, 1.0, pitch, 48_000, "resample"), 48_000)[0]
    assert r1 == pytest.approx(f1 * pitch, rel=0.05)


@pytest.mark.parametrize("voice", ["male", "female"])
def test_preserve_formants_on_the_voices(voice):
    """As for preserve-duration, F0 within 3 % on every track; the level is restored exactly
    (one gain per track)."""
    _check_mode_on_voice(voice, "preserve-formants", level_rel=1e-3, f0_tol=0.03)


@pytest.mark.parametrize("pitch", PITCHES)
@pytest.mark.slow
def test_preserve_formants_keeps_the_voices_formants(pitch):
    """Over the default tracks, F1 and F2 at the same moment (`formant_ratio`) within 5 % of the
    original (bank median; measured 0.972-1.020), where resampling moves them by the factor;
    every track within 16 % (measured: female_moan x1.3 F1 1.15, male_moan x0.7 F1 0.91: F0
    up to 800 Hz, above F1 of the /u/ these end on, where the harmonics sample the envelope
    too sparsely for any measure)."""
    from robopatient.audio.measures import formant_ratio

    bank = load_bank()
    rows = []
    for track in bank.tracks("male") + bank.tracks("female"):
        x = track.samples
        rows.append(formant_ratio(x, render_variant(x, 48_000, 1.0, pitch, 48_000, "preserve-formants"), 48_000))
    median = np.median(rows, axis=0)
    assert np.all(np.abs(median - 1.0) <= 0.05), (pitch, median)
    assert np.all(np.abs(np.array(rows) - 1.0) <= 0.16), (pitch, rows)
    if pitch in (0.7, 1.3):  # the measure can fail: resampling moves the formants by the factor
        x = bank.tracks("male")[1].samples
        moved = formant_ratio(x, render_variant(x, 48_000, 1.0, pitch, 48_000, "resample"), 48_000)
        assert np.all(np.abs(np.array(moved) - 1.0) > 0.2), moved  # measured: F1 0.70, F2 0.77 at x0.7
