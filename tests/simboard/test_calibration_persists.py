"""(e) A saved calibration survives a reset of the board and a power cycle; a corrupt one does not."""

from __future__ import annotations

import time

import pytest

from robopatient.protocol import CalStatus, GetDiag, GetInfo, LoadCal, SaveCal, SetScale, Tare
from robopatient.sources.framed import CommandError

pytestmark = pytest.mark.simboard

SCALES = [2181.5, 2239.25, 2204.75, -2195.0]  # a cell mounted upside down reads negative


def _calibrate(src) -> None:
    src.command(Tare, timeout=3.0, n_samples=32)
    for ch, s in enumerate(SCALES):
        src.command(SetScale, channel=ch, counts_per_n=s)
    src.command(GetInfo)
    assert src.status().info["cal_status"] == CalStatus.UNSAVED


def _reset_and_get_info(board, host, src, timeout_s: float = 10.0) -> dict:
    """Reset the board (its reset pin) and return its INFO once it runs again.

    The host sees a reboot as its sequence numbers starting over (`status().restarts`; the
    host's device timeline continues across it, so time alone cannot tell)."""
    host.device_now(src)  # drain what is waiting
    restarts = src.status().restarts
    board.control("reset")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        src.read(timeout=0.05)
        if src.status().restarts > restarts:
            try:
                src.command(GetDiag)  # the reset cause is in the new board's DIAG
                src.command(GetInfo)
                return src.status().info
            except CommandError:
                pass  # the board is still starting
    raise AssertionError("the board did not come back after the reset")


def test_saved_calibration_survives_a_reset(sim_board, host):
    board = sim_board("--board-id", "7")
    src = host.connect(board.port)
    assert src.status().info["cal_status"] == CalStatus.BLANK
    with pytest.raises(CommandError, match="CAL_INVALID"):
        src.command(LoadCal)  # nothing saved yet
    _calibrate(src)
    offsets = src.status().info["offsets"]
    src.command(SaveCal, timeout=1.0)
    src.command(GetInfo)
    assert src.status().info["cal_status"] == CalStatus.LOADED

    info = _reset_and_get_info(board, host, src)
    assert [e["mcusr"] for e in board.all_events if e["event"] == "reset"] == [0x02]
    assert info["cal_status"] == CalStatus.LOADED
    assert info["scales"] == SCALES and info["offsets"] == offsets
    assert src.status().diag["reset_cause"] == 0x02  # external reset
    # Unsaved changes do not survive.
    src.command(SetScale, channel=0, counts_per_n=1234.0)
    info = _reset_and_get_info(board, host, src)
    assert info["scales"][0] == SCALES[0]


def test_saved_calibration_survives_a_power_cycle_and_corruption_is_flagged(sim_board, host, tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    board = sim_board("--eeprom", str(eeprom), "--board-id", "0x1001", name="first")
    src = host.connect(board.port)
    _calibrate(src)
    offsets = src.status().info["offsets"]
    src.command(SaveCal, timeout=1.0)
    src.close()
    board.stop()
    assert eeprom.stat().st_size == 1024

    board = sim_board("--eeprom", str(eeprom), name="second")  # power on again
    src = host.connect(board.port)
    info = src.status().info
    assert info["cal_status"] == CalStatus.LOADED
    assert info["scales"] == SCALES and info["offsets"] == offsets
    assert info["board_id"] == 0x1001  # kept in EEPROM too
    assert src.status().diag is None or src.status().diag["reset_cause"] == 1
    src.close()
    board.stop()

    data = bytearray(eeprom.read_bytes())
    data[16 + 20] ^= 0x04  # one bit of the record (a scale) flips while the board is off
    eeprom.write_bytes(bytes(data))
    board = sim_board("--eeprom", str(eeprom), name="third")
    src = host.connect(board.port)
    info = src.status().info
    assert info["cal_status"] == CalStatus.CORRUPT
    assert info["scales"] == [1.0] * 4 and info["offsets"] == [0] * 4  # defaults, flagged
    with pytest.raises(CommandError, match="CAL_INVALID"):
        src.command(LoadCal)
