"""Hardware that is not there: one line naming the cause and the remedy, exit 2, for every command;
the kiosk stays up, shows the cause and keeps trying. No sound card: one rule (audio.missing)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from robopatient.audio.player import AudioDeviceError, SilentPlayer, open_output
from robopatient.config import AudioConfig


def robopatient(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    return subprocess.run([sys.executable, "-m", "robopatient", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def one_line(proc: subprocess.CompletedProcess, prefix: str) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith(prefix)]
    assert lines, proc.stderr
    return lines[-1]


@pytest.mark.parametrize("argv, prefix", [
    (["session", "run", "--participant", "P1", "--source", "nidaq", "--audio", "none"], "robopatient session run: "),
    (["teach", "run", "--source", "nidaq", "--case", "appendicitis", "--audio", "none"], "robopatient teach run: "),
    (["monitor", "--source", "nidaq", "--duration", "1"], "robopatient monitor: "),
])
def test_a_missing_ni_driver_is_one_line_and_exit_2(argv, prefix):
    line = one_line(robopatient(*argv), prefix)
    assert "NI-DAQmx driver is not installed" in line and "install NI-DAQmx" in line and "retrying" not in line


@pytest.mark.realtime
def test_the_kiosk_with_a_missing_ni_driver_shows_it_and_stays_up(tmp_path):
    shot = tmp_path / "shot.png"
    proc = robopatient("kiosk", "--source", "nidaq", "--windowed", "--data-dir", tmp_path / "data",
                       "--screenshot", shot, "--exit-after", "3")
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert (tmp_path / "shot-operator.png").stat().st_size > 0


def _no_such_card(missing: str) -> AudioConfig:
    # a device that exists nowhere stands for a missing sound card, on machines with and without one
    return AudioConfig(backend="sounddevice", device="no-such-sound-card-xyz", missing=missing)  # type: ignore[arg-type]


def test_no_sound_card_runs_silent_with_a_notice_by_default():
    notices: list[str] = []
    player = open_output(_no_such_card("silent"), notices)
    try:
        assert isinstance(player, SilentPlayer)
        assert len(notices) == 1 and "audio output device" in notices[0] and "running silent" in notices[0]
        assert "\n" not in notices[0]
    finally:
        player.close()


def test_no_sound_card_refused_when_the_rule_says_so():
    with pytest.raises(AudioDeviceError) as err:
        open_output(_no_such_card("refuse"), [])
    line = err.value.line()
    assert "\n" not in line and "audio output device" in line and "--audio none" in line


def test_a_command_refusing_for_no_sound_card_says_it_in_one_line(tmp_path):
    cfg = tmp_path / "refuse.toml"
    cfg.write_text('[audio]\nmissing = "refuse"\ndevice = "no-such-sound-card-xyz"\n')
    proc = robopatient("session", "run", "--config", cfg, "--participant", "P1", "--autopilot", "parametric",
                       "--out", tmp_path / "data")
    line = one_line(proc, "robopatient session run: ")
    assert "audio output device" in line and "audio.missing" in line
    assert not (tmp_path / "data").exists() or not any((tmp_path / "data").iterdir())
