"""The default voices sound like pain by the listening-proxy measures; graded; reproducible."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
import soundfile as sf

from robopatient.audio import measures, synth
from robopatient.audio.bank import PAIN_LEVELS, default_bank_path, load_bank

FS = 48_000
F0_RANGE = {"male": (200.0, 350.0), "female": (330.0, 550.0)}  # the study's range per voice
CALLS = {c.name: c for c in synth.DEFAULT_CALLS}


@pytest.fixture(scope="module")
def files():
    return {p.stem: sf.read(p, dtype="float64") for p in sorted(default_bank_path().glob("*.wav"))}


@pytest.fixture(scope="module")
def measured(files):
    return {name: measures.measure(x, fs) for name, (x, fs) in files.items()}


def test_twelve_short_16bit_mono_files():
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
    script = default_bank_path().parents[3] / "sounds" / "make_default_voices.py"
    out = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "up to date" in out.stdout


@pytest.mark.parametrize("name", sorted(CALLS))
def test_sounds_like_pain(measured, name):
    """The listening-proxy targets: high F0 in the study's range, a wide contour, bright, a
    moving envelope, an abrupt onset."""
    m = measured[name]
    lo, hi = F0_RANGE[CALLS[name].voice]
    assert lo <= m.f0_median_hz <= hi
    assert m.f0_spread >= 1.5
    assert m.centroid_hz >= 1800.0
    assert m.envelope_spread_db >= 7.0
    assert m.onset_s <= 0.15
    assert m.voiced_fraction > 0.9


@pytest.mark.parametrize("voice", ["male", "female"])
def test_graded_set_rises_in_loudness_pitch_and_spread(measured, voice):
    bank = load_bank()
    names = [bank.tracks(voice)[bank.level_track(voice, lv)].name for lv in PAIN_LEVELS]
    assert names == [f"{voice}_{lv}" for lv in PAIN_LEVELS]
    ms = [measured[n] for n in names]
    for key in ("rms_dbfs", "f0_median_hz", "f0_spread"):
        values = [getattr(m, key) for m in ms]
        assert values[0] < values[1] < values[2], (key, values)


@pytest.mark.parametrize("voice", ["male", "female"])
def test_study_tracks_rise_in_loudness_and_pitch(measured, voice):
    ms = [measured[f"{voice}_{k}"] for k in synth.STUDY_TRACKS]
    for key in ("rms_dbfs", "f0_median_hz"):
        values = [getattr(m, key) for m in ms]
        assert values[0] < values[1] < values[2], (key, values)


@pytest.mark.parametrize("name", sorted(CALLS))
def test_formants_glide_between_the_vowels(name):
    """The synthesis filter follows the vowel tables, start to end: the call's filter driven at
    a steady 120 Hz (where LPC is reliable) shows the start vowel's F1/F2 first, the end's last."""
    call = CALLS[name]
    freqs, _ = synth.formant_tracks(call, int(call.duration_s * FS), FS)
    assert np.allclose(freqs[0], synth.FORMANTS[(call.voice, call.vowel)][0])
    assert np.allclose(freqs[-1], synth.FORMANTS[(call.voice, call.vowel_end)][0])
    steady = dataclasses.replace(call, f0_start_hz=120.0, f0_peak_hz=120.0, f0_end_hz=120.0,
                                 tremor_depth=0.0, roughness=0.0, decay_db=0.0)
    x = synth.synthesise(steady)
    third = len(x) // 3
    for part, vowel in ((x[:third], call.vowel), (x[-third:], call.vowel_end)):
        nominal = synth.FORMANTS[(call.voice, vowel)][0][:2]
        f1, f2 = measures.formants(part, FS)
        assert f1 == pytest.approx(nominal[0], rel=0.25), vowel
        if vowel != "u":  # /u/'s weak F2 sits close to F1: order-14 LPC merges them
            assert f2 == pytest.approx(nominal[1], rel=0.25), vowel


def test_default_bank_manifest_lists_the_tracks_in_pain_order():
    bank = load_bank()
    assert [t.name for t in bank.tracks("male")] == ["male_moan", "male_groan", "male_cry",
                                                     "male_mild", "male_moderate", "male_severe"]
    assert bank.level_track("female", "severe") == 5
