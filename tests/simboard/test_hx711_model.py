"""The simulated HX711s themselves, driven by a probe program (hardware/sim/probe) in the ways the
firmware never uses: gain 64 and channel B reads, and SCK held high past the power-down limit."""

from __future__ import annotations

import os
import select
import subprocess
import time
import tty

import pytest

pytestmark = pytest.mark.simboard


@pytest.fixture(scope="module")
def probe_elf(sim_binaries):
    sim_dir = sim_binaries[1].parent.parent
    run = subprocess.run(["make", "-s", "-C", str(sim_dir), "probe"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    return sim_dir / "build" / "hx711_probe.elf"


def _probe_lines(port: str, last: str, timeout_s: float = 10.0) -> list[str]:
    """Start the probe (one byte) and read its lines until `last` appears."""
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
    try:
        tty.setraw(fd)
        os.write(fd, b"g")
        text = b""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if select.select([fd], [], [], 0.1)[0]:
                text += os.read(fd, 4096)
            lines = text.replace(b"\x00", b"").decode(errors="replace").splitlines()
            if any(line.startswith(last) for line in lines) and text.endswith(b"\n"):
                return lines
        raise AssertionError(f"probe output incomplete: {text!r}")
    finally:
        os.close(fd)


def test_gain_pulses_channel_b_and_power_down(sim_board, probe_elf):
    # Offset 8000 counts on chip 1, no force, no noise: the counts show the input and gain.
    board = sim_board("--offsets", "8000,0,0,0", "--noise-n", "0", elf=probe_elf)
    lines = _probe_lines(board.port, "wake_ms")
    reads = [tuple(int(x) for x in line.split()[1:]) for line in lines if line.startswith("read ")]
    # Each read returns the conversion chosen by the previous read's pulses (power-up: A/128).
    assert reads == [(27, 8000), (26, 4000), (25, 500), (25, 8000)]
    assert "powerdown 1" in lines  # SCK high > 60 us: DOUT high, the chips are off
    wake = [int(line.split()[1]) for line in lines if line.startswith("wake_ms")]
    assert wake and 45 <= wake[0] <= 66  # settling after power-up: 4 periods + the chip's phase
    assert lines[0] == "mcusr 1"  # power-on

    # The probe then hangs with the watchdog on: the board resets and the probe starts over,
    # with the chips still converting (they are not reset with the MCU).
    assert board.wait_event("reset")["mcusr"] == 0x08  # WDRF
    stats = board.stats()
    assert stats["power_downs"] == 1 and stats["resets"] == 1
    assert stats["bursts_not_25_pulses"] >= 2
    again = _probe_lines(board.port, "wake_ms")
    assert again[0] == "mcusr 8"
    assert [tuple(int(x) for x in line.split()[1:]) for line in again if line.startswith("read ")] == reads
    assert board.stats()["power_downs"] == 2
