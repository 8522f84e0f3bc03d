"""The default voices stay voice-like: F0 range, formant peaks, pain ordering, file format."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import soundfile as sf
from scipy import linalg, signal

from robopatient.audio import synth
from robopatient.audio.bank import default_bank_path, load_bank

FS = 48_000
F0_RANGE = {"male": (95.0, 155.0), "female": (195.0, 305.0)}  # the brief: 100-150, 200-300 Hz
CALLS = {c.name: c for c in synth.DEFAULT_CALLS}


def _f0_track(x: np.ndarray, fs: int = FS) -> np.ndarray:
    """Autocorrelation F0 per 40 ms frame of the sounding part (an independent estimate)."""
    n, hop = int(0.04 * fs), int(0.01 * fs)
    frames = [x[i:i + n] for i in range(0, len(x) - n, hop)]
    loud = max(float(np.sqrt(np.mean(f**2))) for f in frames)
    lo, hi = fs // 450, fs // 60
    out = []
    for f in frames:
        if np.sqrt(np.mean(f**2)) < 0.2 * loud:
            continue
        seg = (f - f.mean()) * np.hanning(n)
        ac = np.correlate(seg, seg, "full")[n - 1:]
        k = lo + int(np.argmax(ac[lo:hi]))
        # parabolic interpolation of the peak: sub-sample lag
        a, b, c = ac[k - 1], ac[k], ac[k + 1]
        out.append(fs / (k + 0.5 * (a - c) / (a - 2 * b + c)))
    return np.array(out)


def _formants(x: np.ndarray, fs: int = FS) -> np.ndarray:
    """Median F1, F2 from LPC roots (order 14 at 12 kHz) over the sustained frames."""
    y = signal.resample_poly(x, 1, 4)
    fs2 = fs / 4
    order, n = 14, int(0.03 * fs2)
    frames = [y[i:i + n] for i in range(0, len(y) - n, n // 2)]
    loud = max(float(np.sqrt(np.mean(f**2))) for f in frames)
    found = []
    for f in frames:
        if np.sqrt(np.mean(f**2)) < 0.3 * loud:
            continue
        f = np.append(f[0], f[1:] - 0.63 * f[:-1]) * np.hamming(n)  # pre-emphasis
        r = np.correlate(f, f, "full")[n - 1:n + order]
        a = linalg.solve_toeplitz(r[:order], -r[1:order + 1])
        roots = np.roots(np.concatenate([[1.0], a]))
        roots = roots[np.imag(roots) > 0]
        freqs = np.angle(roots) * fs2 / (2 * np.pi)
        bws = -np.log(np.abs(roots)) * fs2 / np.pi
        freqs = np.sort(freqs[(bws < 500) & (freqs > 150)])
        if len(freqs) >= 2:
            found.append(freqs[:2])
    return np.median(np.array(found), axis=0)


@pytest.fixture(scope="module")
def files():
    return {p.stem: sf.read(p, dtype="float64") for p in sorted(default_bank_path().glob("*.wav"))}


def test_six_short_16bit_mono_files():
    paths = sorted(default_bank_path().glob("*.wav"))
    assert sorted(p.stem for p in paths) == sorted(CALLS)
    for p in paths:
        info = sf.info(p)
        assert (info.channels, info.subtype, info.samplerate) == (1, "PCM_16", FS), p.name
        assert 0.5 < info.duration <= 1.5, p.name


def test_committed_files_are_what_the_script_makes(tmp_path):
    """Deterministic: the shipped WAVs equal a fresh synthesis, sample for sample."""
    for path in synth.write_default_voices(tmp_path):
        fresh = sf.read(path, dtype="int16")[0]
        shipped = sf.read(default_bank_path() / path.name, dtype="int16")[0]
        assert np.array_equal(fresh, shipped), path.name


def test_generating_script_check_mode():
    script = default_bank_path() / "make_default_voices.py"
    out = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "up to date" in out.stdout


@pytest.mark.parametrize("name", sorted(CALLS))
def test_f0_stays_in_the_voice_range(files, name):
    x, fs = files[name]
    f0 = _f0_track(x, fs)
    lo, hi = F0_RANGE[CALLS[name].voice]
    assert len(f0) > 20
    assert lo <= np.percentile(f0, 2) and np.percentile(f0, 98) <= hi, (f0.min(), f0.max())


@pytest.mark.parametrize("name", sorted(CALLS))
def test_formant_peaks_match_the_vowel(files, name):
    x, fs = files[name]
    call = CALLS[name]
    nominal = synth.FORMANTS[(call.voice, call.vowel)][0][:2]
    f1, f2 = _formants(x, fs)
    assert f1 == pytest.approx(nominal[0], rel=0.2) and f2 == pytest.approx(nominal[1], rel=0.2)


@pytest.mark.parametrize("voice", ["male", "female"])
def test_more_pain_is_higher_louder_and_moves_more(files, voice):
    order = [f"{voice}_moan", f"{voice}_groan", f"{voice}_cry"]
    tracks = [_f0_track(*files[n]) for n in order]
    medians = [np.median(t) for t in tracks]
    spans = [np.percentile(t, 95) - np.percentile(t, 5) for t in tracks]
    rms = [np.sqrt(np.mean(files[n][0] ** 2)) for n in order]
    assert medians[0] < medians[1] < medians[2]
    assert spans[0] < spans[1] < spans[2]
    assert rms[0] < rms[1] < rms[2]


def test_vowels_differ_as_u_schwa_a(files):
    """F1: /u/ < /@/ < /a/ ; F2: /a/ and /u/ back vowels below the central schwa."""
    for voice in ("male", "female"):
        u, schwa, a = (_formants(*files[f"{voice}_{k}"]) for k in ("moan", "groan", "cry"))
        assert u[0] < schwa[0] < a[0]
        assert u[1] < schwa[1] and a[1] < schwa[1]


def test_voices_are_voiced_not_noise(files):
    """A harmonic spectrum: strong autocorrelation at the pitch period."""
    for name, (x, fs) in files.items():
        mid = x[len(x) // 3:len(x) // 3 + int(0.04 * fs)]
        mid = mid - mid.mean()
        ac = np.correlate(mid, mid, "full")[len(mid) - 1:]
        lo, hi = fs // 450, fs // 60
        assert ac[lo:hi].max() / ac[0] > 0.5, name


def test_default_bank_manifest_lists_the_tracks_in_pain_order():
    bank = load_bank()
    assert [t.name for t in bank.tracks("male")] == ["male_moan", "male_groan", "male_cry"]
