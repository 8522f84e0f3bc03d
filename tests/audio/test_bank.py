"""Voice banks: the default voices, the study's layout, any WAV format, level rules, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from robopatient.audio import bank as bank_mod
from robopatient.audio.bank import (
    PEAK_LIMIT,
    TARGET_RMS,
    BankError,
    default_bank_path,
    load_bank,
    read_wav,
    sounding_rms,
)


def _tone(rate: int, seconds: float, freq: float = 220.0, amp: float = 0.5) -> np.ndarray:
    t = np.arange(int(rate * seconds)) / rate
    return amp * np.sin(2 * np.pi * freq * t)


def test_default_bank_loads_with_no_arguments():
    bank = load_bank()
    assert bank.path == default_bank_path()
    assert set(bank.voices) == {"male", "female"}
    for voice, tracks in bank.voices.items():
        assert [t.name for t in tracks] == [f"{voice}_{k}" for k in
                                            ("moan", "groan", "cry", "mild", "moderate", "severe")]
        for t in tracks:
            assert t.samples.dtype == np.float32 and t.samples.ndim == 1
            assert t.samplerate == 48_000 and 0.5 < t.duration_s <= 1.5
        # level "voice": the loudest track of each voice sits at the target RMS,
        # and more pain stays louder
        rms = [sounding_rms(t.samples, t.samplerate) for t in tracks]
        assert max(rms) == pytest.approx(TARGET_RMS, rel=1e-3)
        assert rms[0] < rms[1] < rms[2] and rms[3] < rms[4] < rms[5]
        assert max(float(np.max(np.abs(t.samples))) for t in tracks) <= PEAK_LIMIT + 1e-6


def test_study_layout_loads(shared_dir):
    folder = shared_dir / "assets" / "robopatient-ppo" / "sounds"
    bank = load_bank(folder)
    assert set(bank.voices) == {"male", "female"}
    loudest = []
    for voice, tracks in bank.voices.items():
        assert [t.source.name for t in tracks] == [f"painsound{voice}{n}.wav" for n in (1, 2, 3)]
        assert all(t.samplerate == 96_000 for t in tracks)  # the study's 24-bit 96 kHz files
        loudest.append(max(sounding_rms(t.samples, t.samplerate) for t in tracks))
    # Both voices equally loud; these spiky recordings hit the peak limit before the target RMS.
    assert loudest[0] == pytest.approx(loudest[1], rel=1e-3) and loudest[0] < TARGET_RMS
    peaks = [float(np.max(np.abs(t.samples))) for ts in bank.voices.values() for t in ts]
    assert max(peaks) == pytest.approx(PEAK_LIMIT, rel=1e-4)


def test_study_bank_plays_through_the_silent_player(shared_dir):
    from robopatient.audio import open_player
    from robopatient.config import AudioConfig

    player = open_player(AudioConfig(backend="none"), shared_dir / "assets" / "robopatient-ppo" / "sounds")
    player.set_voice("female")
    assert player.grid.size == 48
    # 96 kHz resampled to 48 kHz; pitch 0.7 lengthens by 1/0.7
    t0 = player.bank.tracks("female")[0]
    n = len(player.variant(player.variant_id(0, 0, 0)))
    assert n == pytest.approx(t0.duration_s * 48_000 / 0.7, abs=2)


@pytest.mark.parametrize("subtype,channels,rate", [
    ("PCM_U8", 1, 22_050), ("PCM_16", 2, 44_100), ("PCM_24", 1, 96_000),
    ("PCM_32", 4, 48_000), ("FLOAT", 2, 8_000), ("DOUBLE", 1, 192_000)])
def test_any_rate_depth_and_channel_count(tmp_path, subtype, channels, rate):
    x = _tone(rate, 0.3)
    data = np.stack([x] * channels, axis=1) if channels > 1 else x
    path = tmp_path / "t.wav"
    sf.write(path, data, rate, subtype=subtype)
    mono, got_rate = read_wav(path)
    assert got_rate == rate and mono.ndim == 1 and len(mono) == len(x)
    tol = 0.02 if subtype == "PCM_U8" else 1e-3
    assert np.max(np.abs(mono - x)) < tol


def test_channels_are_averaged(tmp_path):
    path = tmp_path / "st.wav"
    left, right = _tone(48_000, 0.2, amp=0.4), _tone(48_000, 0.2, amp=0.2)
    sf.write(path, np.stack([left, right], axis=1), 48_000, subtype="FLOAT")
    mono, _ = read_wav(path)
    assert np.allclose(mono, 0.3 * left / 0.4, atol=1e-6)


def _manifest(folder: Path, text: str) -> Path:
    (folder / "bank.toml").write_text(text, encoding="utf-8")
    return folder


def _write(folder: Path, name: str, amp: float, rate: int = 48_000) -> None:
    sf.write(folder / name, _tone(rate, 0.4, amp=amp), rate, subtype="PCM_16")


MANIFEST = 'schema = "robopatient.bank/1"\nlevel = "{level}"\n[voices]\nv = ["a.wav", "b.wav"]\n'


@pytest.mark.parametrize("level", ["voice", "track", "as-recorded"])
def test_level_modes(tmp_path, level):
    _write(tmp_path, "a.wav", 0.05)
    _write(tmp_path, "b.wav", 0.2, rate=44_100)
    bank = load_bank(_manifest(tmp_path, MANIFEST.format(level=level)))
    a, b = (t.samples for t in bank.tracks("v"))
    ra, rb = sounding_rms(a, 48_000), sounding_rms(b, 44_100)
    if level == "voice":  # relative level kept, loudest at the target
        assert rb == pytest.approx(TARGET_RMS, rel=1e-3) and ra / rb == pytest.approx(0.25, rel=1e-2)
    elif level == "track":
        assert ra == pytest.approx(TARGET_RMS, rel=1e-3) and rb == pytest.approx(TARGET_RMS, rel=1e-3)
    else:  # the files' own levels
        assert np.max(np.abs(b)) == pytest.approx(0.2, rel=1e-3)


def test_peak_limit_scales_the_whole_bank(tmp_path):
    """A spiky track whose target RMS would need peaks above -6 dBFS pulls the bank down."""
    rate = 48_000
    spiky = np.zeros(rate // 2)
    spiky[::2400] = 0.9  # clicks: high crest factor
    sf.write(tmp_path / "a.wav", spiky, rate, subtype="PCM_16")
    _write(tmp_path, "b.wav", 0.3)
    bank = load_bank(_manifest(tmp_path, MANIFEST.format(level="track")))
    a, b = (t.samples for t in bank.tracks("v"))
    assert float(np.max(np.abs(a))) == pytest.approx(PEAK_LIMIT, rel=1e-3)
    # same factor for the other track: the two stay equally loud
    assert sounding_rms(a, rate) == pytest.approx(sounding_rms(b, rate), rel=2e-2)
    assert sounding_rms(b, rate) < TARGET_RMS


def test_default_bank_is_package_data():
    # inside the package, so a wheel and a bundle (which collects package data) carry it
    import robopatient
    path = default_bank_path()
    assert (path / "bank.toml").is_file()
    assert path.is_relative_to(Path(robopatient.__file__).parent)


# ------------------------------------------------------------------------------------ errors


def test_missing_file(tmp_path):
    _write(tmp_path, "a.wav", 0.1)
    with pytest.raises(BankError, match=r"sound file not found: .*b\.wav"):
        load_bank(_manifest(tmp_path, MANIFEST.format(level="voice")))


def test_unsupported_format(tmp_path):
    _write(tmp_path, "a.wav", 0.1)
    (tmp_path / "b.wav").write_bytes(b"ID3\x03\x00 this is an mp3 tag, not a WAV file" * 20)
    with pytest.raises(BankError, match=r"b\.wav: not a readable sound file"):
        load_bank(_manifest(tmp_path, MANIFEST.format(level="voice")))


def test_empty_file(tmp_path):
    _write(tmp_path, "a.wav", 0.1)
    sf.write(tmp_path / "b.wav", np.zeros(0), 48_000, subtype="PCM_16")
    with pytest.raises(BankError, match=r"b\.wav: the file holds no samples"):
        load_bank(_manifest(tmp_path, MANIFEST.format(level="voice")))


def test_zero_byte_file(tmp_path):
    (tmp_path / "painsoundmale1.wav").write_bytes(b"")
    with pytest.raises(BankError, match="not a readable sound file"):
        load_bank(tmp_path)


def test_silent_file(tmp_path):
    sf.write(tmp_path / "painsoundmale1.wav", np.zeros(4800), 48_000, subtype="PCM_16")
    with pytest.raises(BankError, match="the file is silent"):
        load_bank(tmp_path)


def test_folder_without_a_bank(tmp_path):
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(BankError, match="no bank.toml and no painsound<voice><n>.wav files"):
        load_bank(tmp_path)
    with pytest.raises(BankError, match="voice bank not found"):
        load_bank(tmp_path / "nowhere")


@pytest.mark.parametrize("text,match", [
    ('schema = "other/1"\n[voices]\nv = ["a.wav"]\n', "schema must be"),
    ('schema = "robopatient.bank/1"\n', r"\[voices\] must map"),
    ('schema = "robopatient.bank/1"\n[voices]\nv = "a.wav"\n', "must be a list of file names"),
    ('schema = "robopatient.bank/1"\nlevle = "x"\n[voices]\nv = ["a.wav"]\n', "unknown keys levle"),
    ('schema = "robopatient.bank/1"\nlevels = "x"\n[voices]\nv = ["a.wav"]\n', "levels.*must be a table"),
    ('schema = "robopatient.bank/1"\nlevel = "loud"\n[voices]\nv = ["a.wav"]\n', "level 'loud' is not allowed"),
    ('schema = "robopatient.bank/1"\n[voices]\nv = []\n', "at least one track"),
    ('schema = = 1', "not valid TOML"),
])
def test_bad_manifest(tmp_path, text, match):
    _write(tmp_path, "a.wav", 0.1)
    with pytest.raises(BankError, match=match):
        load_bank(_manifest(tmp_path, text))


def test_unknown_voice_names_the_voices():
    with pytest.raises(BankError, match="has no voice 'robot'; voices: male, female"):
        load_bank().tracks("robot")


def test_study_pattern_orders_by_number(tmp_path):
    for n in (3, 1, 2, 10):
        _write(tmp_path, f"painsoundfemale{n}.wav", 0.1 * n / 10)
    files = bank_mod.study_layout(tmp_path)
    assert [f.name for f in files["female"]] == [f"painsoundfemale{n}.wav" for n in (1, 2, 3, 10)]


def test_non_finite_samples(tmp_path):
    x = _tone(48_000, 0.1)
    x[100] = np.nan
    sf.write(tmp_path / "painsoundmale1.wav", x, 48_000, subtype="FLOAT")
    with pytest.raises(BankError, match="non-finite samples"):
        load_bank(tmp_path)


# ------------------------------------------------------------------------------------ pain levels


def test_graded_levels_follow_the_study_tracks(tmp_path):
    for name in ("a", "b", "c", "mild", "mod", "sev"):
        _write(tmp_path, f"{name}.wav", 0.1)
    (tmp_path / "bank.toml").write_text(
        'schema = "robopatient.bank/1"\n[voices]\nmale = ["a.wav", "b.wav", "c.wav"]\n'
        '[levels]\nmale = ["mild.wav", "mod.wav", "sev.wav"]\n')
    bank = load_bank(tmp_path)
    assert [bank.level_track("male", lv) for lv in ("mild", "moderate", "severe")] == [3, 4, 5]
    assert bank.tracks("male")[5].name == "sev"


def test_a_bank_without_levels_grades_with_its_study_tracks(tmp_path):
    for name in ("a", "b", "c"):
        _write(tmp_path, f"{name}.wav", 0.1)
    (tmp_path / "bank.toml").write_text('schema = "robopatient.bank/1"\n[voices]\nmale = ["a.wav", "b.wav", "c.wav"]\n')
    bank = load_bank(tmp_path)
    assert [bank.level_track("male", lv) for lv in ("mild", "moderate", "severe")] == [0, 1, 2]
    with pytest.raises(BankError, match="pain level"):
        bank.level_track("male", "agony")


def test_levels_must_name_three_files_of_a_known_voice(tmp_path):
    for name in ("a", "b"):
        _write(tmp_path, f"{name}.wav", 0.1)
    (tmp_path / "bank.toml").write_text('schema = "robopatient.bank/1"\n[voices]\nmale = ["a.wav"]\n'
                                        '[levels]\nmale = ["b.wav"]\n')
    with pytest.raises(BankError, match="levels.male must list 3"):
        load_bank(tmp_path)
    (tmp_path / "bank.toml").write_text('schema = "robopatient.bank/1"\n[voices]\nmale = ["a.wav"]\n'
                                        '[levels]\nfemale = ["a.wav", "a.wav", "a.wav"]\n')
    with pytest.raises(BankError, match="levels.female names a voice"):
        load_bank(tmp_path)
