"""The wire and the port: malformed data, drops, unplug and replug of the emulated board, a
board calibration that is nonsense, and ports that are missing, busy or silent."""

from __future__ import annotations

import json
import os
import threading
import time

import pytest

from robopatient.protocol import Info, Sample, encode


def _monitor(faults, *args, timeout=60):
    return faults.robopatient("monitor", *args, timeout=timeout)


def _strict_json(text: str) -> dict:
    def refuse(name):
        raise ValueError(f"non-finite {name} in the JSON output")
    return json.loads(text, parse_constant=refuse)


def _monitor_during(faults, emu, seconds: float, *commands: str):
    """`monitor` on the emulator's pty for `seconds`; the emulator commands 1.5 s into it."""
    box = {}
    t = threading.Thread(target=lambda: box.update(res=_monitor(
        faults, "--source", "serial", "--port", emu.pty, "--duration", str(seconds), "--json")))
    t.start()
    time.sleep(1.5)
    for c in commands:
        assert emu.send(c).startswith("OK")
    t.join(60)
    return box["res"]


@pytest.mark.realtime
def test_corrupt_and_dropped_frames_cost_only_those_frames(faults, emulator):
    emu = emulator("--rate", "80", "--profile", "press:12:1")
    res = _monitor_during(faults, emu, 4, "corrupt 7", "drop 5")
    assert res.returncode == 0, res.stderr
    s = _strict_json(res.stdout)
    assert s["crc_errors"] + s["framing_errors"] == 7
    assert s["seq_gaps"] == 12  # the 7 corrupted and the 5 dropped frames, and nothing else
    assert s["frames"] > 250 and s["link"] == "connected"


@pytest.mark.realtime
def test_unplug_and_replug_of_the_emulated_board_reconnects_and_counts_the_gap(faults, emulator):
    res = _monitor_during(faults, emulator("--rate", "80"), 6, "disconnect 1.5")
    assert res.returncode == 0, res.stderr
    s = _strict_json(res.stdout)
    assert s["reconnects"] >= 1 and s["link"] == "connected"
    assert s["gaps_s"] and 1.0 < s["gaps_s"][0] < 4.0
    assert s["frames"] > 80 * 2.5  # frames flowed again after the replug


class _FakeBoard:
    """A pty that streams INFO frames with a nonsense calibration, then samples."""

    def __init__(self, scales):
        self.master, self.slave = os.openpty()
        os.set_blocking(self.master, False)
        self.port = os.ttyname(self.slave)
        self.scales = scales
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        seq, t_us = 0, 0
        while not self._stop.is_set():
            try:
                os.read(self.master, 4096)  # the host's commands: ignored
            except (BlockingIOError, OSError):
                pass
            out = b""
            if seq % 40 == 0:
                out += encode(Info(seq=seq & 0xFFFF, t_us=t_us, rate_hz=80, offsets=(0, 0, 0, 0),
                                   scales=self.scales))
                seq += 1
            out += encode(Sample(seq=seq & 0xFFFF, t_us=t_us, counts=(2000, 2000, 2000, 2000), total_mn=4000))
            seq, t_us = seq + 1, t_us + 12_500
            try:
                os.write(self.master, out)
            except (BlockingIOError, OSError):
                pass
            time.sleep(0.0125)

    def close(self):
        self._stop.set()
        self.thread.join(2)
        os.close(self.master)
        os.close(self.slave)


@pytest.mark.parametrize("bad", [0.0, float("nan")])
def test_a_board_calibration_of_zero_or_nan_is_refused_and_forces_stay_finite(faults, bad):
    board = _FakeBoard((2180.0, bad, 2205.0, 2195.0))
    try:
        res = _monitor(faults, "--source", "serial", "--port", board.port, "--duration", "1.5", "--json")
    finally:
        board.close()
    assert res.returncode == 0, res.stderr
    s = _strict_json(res.stdout)  # no NaN anywhere: the output stays valid JSON
    assert s["frames"] > 50 and s["max_total_n"] is not None


def test_monitor_serial_without_a_board_names_the_port_and_fails(faults):
    out = _monitor(faults, "--source", "serial", "--port", "/dev/does-not-exist", "--duration", "0.5", "--json")
    assert out.returncode == 2 and out.stdout == ""
    assert "/dev/does-not-exist" in out.stderr and "No such file" in out.stderr
    assert "retrying" not in out.stderr  # a one-shot command does not retry


def test_monitor_on_a_busy_port_says_who_cannot_open_it(faults, emulator):
    import serial
    emu = emulator("--rate", "80")
    with serial.Serial(emu.pty, 115200, exclusive=True):
        out = _monitor(faults, "--source", "serial", "--port", emu.pty, "--duration", "1", "--json")
    assert out.returncode == 2
    assert emu.pty in out.stderr and "lock" in out.stderr.lower()


@pytest.mark.realtime
def test_monitor_on_a_silent_port_fails_with_the_reason(faults):
    master, slave = os.openpty()  # a port that opens but where no board answers
    try:
        port = os.ttyname(slave)
        out = _monitor(faults, "--source", "serial", "--port", port, "--duration", "1.5", "--json")
    finally:
        os.close(master)
        os.close(slave)
    assert out.returncode == 2
    assert json.loads(out.stdout)["frames"] == 0
    assert f"serial:{port}: no frames for" in out.stderr


def test_run_on_a_missing_port_names_it_and_fails_instead_of_waiting(faults, tmp_path):
    """A one-shot run reports the port and the error (exit 2) rather than sitting in the tare."""
    res = faults.robopatient("session", "run", "--participant", "P1", "--source", "serial", "--port",
                             "/dev/nonexistent", "--audio", "none", "--out", tmp_path / "o", timeout=60)
    assert res.returncode == 2
    assert __import__("re").search(r"serial:/dev/nonexistent: cannot open \(.*No such file", res.stderr)
    assert not (tmp_path / "o").exists()  # no empty session folder is left behind




def test_the_kiosk_keeps_retrying_a_missing_port_and_names_it_on_the_operator_window(qtbot, tmp_path):
    """Unlike a one-shot command, the kiosk waits for the board: it says which port and why."""
    import dataclasses

    from robopatient.audio import open_player
    from robopatient.config import Config
    from robopatient.sources import open_source
    from robopatient.ui.study.controller import KioskController
    cfg = Config()
    cfg = dataclasses.replace(cfg, audio=dataclasses.replace(cfg.audio, backend="none"))
    source = open_source(cfg, "serial", port="/dev/nonexistent-board")
    source.start()
    player = open_player(cfg.audio)
    c = KioskController(cfg, source, player, data_dir=tmp_path, kiosk=True)
    try:
        c.show(windowed=True)
        qtbot.wait(1500)  # a few reconnect attempts
        c.tick_slow()
        text = c.operator.device.labels["message"].text()
        assert "/dev/nonexistent-board" in text and "No such file" in text and "retrying" in text
        assert not c._shut
    finally:
        c.dispose()
        source.close()
        player.close()
