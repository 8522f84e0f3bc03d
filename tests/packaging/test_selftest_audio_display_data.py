"""The audio, display and data-folder checks: each one's pass path and its failure paths."""

from __future__ import annotations

import dataclasses
import os
import shutil
import sys
from pathlib import Path

import pytest

from robopatient.config import Config, UIConfig
from robopatient.selftest import checks

# --------------------------------------------------------------------------- audio


def test_silent_backend_passes_and_says_nothing_was_played():
    r = checks.check_audio(Config(), "none")
    assert r.outcome == "PASS", r
    assert "no output device checked" in r.detail
    assert "robopatient-default" in r.detail  # the default voices loaded and rendered


def test_named_device_that_does_not_exist_fails_with_remedy():
    config = Config()
    config = dataclasses.replace(config, audio=dataclasses.replace(config.audio, device="robopatient-no-such-device"))
    r = checks.check_audio(config, "sounddevice")
    assert r.outcome == "FAIL"
    assert "not found" in r.detail or "no audio output device" in r.detail
    assert r.remedy == checks.AUDIO_DEVICE_REMEDY


def test_unusable_voice_bank_fails_with_remedy(tmp_path):
    config = Config()  # an empty folder as the bank: no manifest, no study-layout files
    config = dataclasses.replace(config, audio=dataclasses.replace(config.audio, bank=str(tmp_path)))
    r = checks.check_audio(config, "none")
    assert r.outcome == "FAIL"
    assert str(tmp_path) in r.detail
    assert "audio.bank" in r.remedy


@pytest.fixture(scope="module")
def jack_env():
    """A private JACK dummy server: a real PortAudio output stream for a child process."""
    from robopatient.audio import loopback
    if shutil.which("jackd") is None:
        pytest.skip("missing tool: jackd is not installed (apt-get install jackd2)")
    with loopback.JackServer(rate=48_000, period=256) as server:
        yield {"JACK_DEFAULT_SERVER": server.name}


@pytest.mark.jack
def test_real_stream_reports_trigger_to_output_latency(jack_env, quick_toml, selftest_json, tmp_path):
    rc, results, out = selftest_json("--audio", "sounddevice", "--display", "offscreen", "--config",
                                     str(quick_toml), "--data-dir", str(tmp_path), env=jack_env)
    audio = results["audio output"]
    assert audio["outcome"] == "PASS", out.stdout + out.stderr
    assert "ms after the trigger" in audio["detail"] and "system" in audio["detail"]


@pytest.mark.jack
def test_latency_above_the_limit_fails_with_remedy(jack_env, tmp_path, selftest_json):
    toml = tmp_path / "strict.toml"
    toml.write_text("[selftest]\nsource_s = 1.4\naudio_latency_max_ms = 0.001\n", encoding="utf-8")
    rc, results, out = selftest_json("--audio", "sounddevice", "--display", "offscreen", "--config",
                                     str(toml), "--data-dir", str(tmp_path), env=jack_env)
    audio = results["audio output"]
    assert audio["outcome"] == "FAIL", out.stdout
    assert "more than 0 ms" in audio["detail"]
    assert audio["remedy"] == checks.AUDIO_LATENCY_REMEDY
    assert rc == 1


# --------------------------------------------------------------------------- display


def test_offscreen_display_passes_and_says_it_is_headless():
    r = checks.DisplayProbe("offscreen").result(UIConfig())
    assert r.outcome == "PASS", r
    assert "Qt offscreen" in r.detail and "no physical screen checked" in r.detail


def test_unavailable_qt_platform_fails_with_qt_reason():
    r = checks.DisplayProbe("robopatient-no-such-platform").result(UIConfig())
    assert r.outcome == "FAIL"
    assert "platform plugin" in r.detail  # Qt's own diagnosis is passed on
    assert r.remedy == checks.DISPLAY_REMEDY


@pytest.mark.skipif(sys.platform != "linux", reason="X11 display variables are Linux's")
def test_no_desktop_session_fails(monkeypatch):
    # What a kiosk started before the desktop (or over SSH) sees: xcb and no DISPLAY.
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    r = checks.DisplayProbe("xcb").result(UIConfig())
    assert r.outcome == "FAIL"
    assert r.remedy == checks.DISPLAY_REMEDY


def test_configured_screen_that_is_not_there_fails():
    r = checks.DisplayProbe("offscreen").result(UIConfig(participant_screen=1, operator_screen=2))
    assert r.outcome == "FAIL"
    assert "ui.participant_screen = 1" in r.detail and "ui.operator_screen = 2" in r.detail
    assert r.remedy == checks.SCREEN_REMEDY


def test_display_probe_that_hangs_fails_after_the_timeout():
    r = checks.DisplayProbe("offscreen", timeout_s=0.01).result(UIConfig())
    assert r.outcome == "FAIL" and "within" in r.detail


# --------------------------------------------------------------------------- data folder


def test_writable_folder_passes_and_leaves_nothing(tmp_path):
    r = checks.check_data_folder(tmp_path, min_free_mb=1)
    assert r.outcome == "PASS", r
    assert list(tmp_path.iterdir()) == []


def test_missing_folder_is_checked_where_it_will_be_created(tmp_path):
    r = checks.check_data_folder(tmp_path / "a" / "b", min_free_mb=1)
    assert r.outcome == "PASS" and "will be created" in r.detail
    assert not (tmp_path / "a").exists()  # a check changes nothing


def test_file_in_the_way_fails(tmp_path):
    (tmp_path / "data").write_text("not a folder")
    r = checks.check_data_folder(tmp_path / "data" / "sessions", min_free_mb=1)
    assert r.outcome == "FAIL" and "is a file" in r.detail
    assert "session.data_dir" in r.remedy and "--data-dir" in r.remedy


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="needs Linux sysfs")
def test_unwritable_folder_fails():
    # sysfs refuses new files even to root (tests here may run as root, where chmod does not bite).
    r = checks.check_data_folder("/sys/kernel", min_free_mb=1)
    assert r.outcome == "FAIL" and "cannot write" in r.detail
    assert "session.data_dir" in r.remedy


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes through permissions")
def test_read_only_folder_fails(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        r = checks.check_data_folder(folder, min_free_mb=1)
    finally:
        folder.chmod(0o700)
    assert r.outcome == "FAIL" and "cannot write" in r.detail


def test_not_enough_free_space_fails(tmp_path):
    free_mb = shutil.disk_usage(tmp_path).free / 1e6
    r = checks.check_data_folder(tmp_path, min_free_mb=free_mb * 10)
    assert r.outcome == "FAIL" and "MB free" in r.detail
    assert "Free disk space" in r.remedy
