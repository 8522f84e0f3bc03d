"""The serial source against `robopatient emulate` on a real pty."""

import time

import numpy as np
import pytest

from robopatient.config import SerialConfig
from robopatient.protocol import Ping, SaveCal, SetScale, Tare
from robopatient.sources import LinkState, RawBlock
from robopatient.sources.framed import CommandError
from robopatient.sources.serial_source import SerialSource


def _source(path) -> SerialSource:
    return SerialSource(SerialConfig(reconnect_initial_s=0.05, reconnect_max_s=0.2), port=str(path))


@pytest.mark.realtime
def test_ten_seconds_at_80_hz_lose_no_frame(emulator, drain):
    emu = emulator("--rate", "80")
    src = _source(emu.pty)
    src.start()
    try:
        blocks = drain(src, 10.0)
    finally:
        st = src.status()
        src.close()
    raw = RawBlock.concat(blocks)
    assert st.seq_gaps == 0 and st.crc_errors == 0 and st.framing_errors == 0
    assert 10.0 * 80 * 0.9 < len(raw) < 10.0 * 80 * 1.1
    period = np.diff(raw.t_device_s)
    # No sample period missing on the device timeline (sequence numbers also count DIAG frames).
    assert abs(np.median(period) - 1 / 80) < 1e-4 and period.max() < 1.5 / 80
    assert st.info is not None and st.info["rate_hz"] == 80 and st.diag is not None


def test_injected_corruption_is_counted_exactly(emulator, drain):
    emu = emulator("--rate", "200")
    src = _source(emu.pty)
    src.start()
    try:
        drain(src, 0.5)
        assert emu.send("corrupt 7") == "OK corrupt 7"
        drain(src, 1.0)
        assert emu.send("drop 3") == "OK drop 3"
        drain(src, 1.0)
    finally:
        st = src.status()
        src.close()
    assert st.crc_errors + st.framing_errors == 7
    assert st.seq_gaps == 7 + 3  # corrupted frames are lost too


@pytest.mark.realtime
def test_pty_closed_and_reopened_reconnects_and_reports_the_gap(emulator, drain):
    emu = emulator("--rate", "80")
    src = _source(emu.link)  # the symlink follows the new pty
    src.start()
    try:
        drain(src, 0.5)
        assert emu.send("disconnect 0.8") == "OK disconnect 0.8"
        lost = drain(src, 2.5)
        events = src.events()
    finally:
        st = src.status()
        src.close()
    states = [e.state for e in events]
    assert LinkState.DISCONNECTED in states
    assert states[-1] == LinkState.CONNECTED and st.reconnects == 1
    gap = [e.gap_s for e in events if e.state == LinkState.CONNECTED][-1]
    assert 0.7 < gap < 2.0
    assert st.gaps_s == [pytest.approx(gap)]
    after = RawBlock.concat(lost)
    assert after.t_host_s[-1] - after.t_host_s[0] > 1.0  # data flowed again after the gap


def test_commands_are_acknowledged_or_refused_with_a_reason(emulator, drain):
    emu = emulator("--rate", "80")
    src = _source(emu.pty)
    src.start()
    try:
        assert src.command(Ping).cmd_seq > 0
        with pytest.raises(CommandError, match="OUT_OF_RANGE"):
            src.command(SetScale, channel=7, counts_per_n=100.0)
        with pytest.raises(CommandError, match="OUT_OF_RANGE"):
            src.command(Tare, n_samples=0)
        src.command(Tare, timeout=2.0, n_samples=16)
        src.command(SaveCal)
        drain(src, 0.3)
        assert src.status().info is not None
    finally:
        src.close()


def test_dead_channel_sets_its_fault_bit(emulator, drain):
    emu = emulator("--rate", "80")
    src = _source(emu.pty)
    src.start()
    try:
        drain(src, 0.3)
        emu.send("dead 3")
        blocks = drain(src, 0.5)
    finally:
        st = src.status()
        src.close()
    assert st.faults == [False, False, True, False]
    assert RawBlock.concat(blocks).status[-1, 2] & 0x4


def test_missing_port_is_reported_not_raised(tmp_path):
    src = _source(tmp_path / "no-such-port")
    src.start(wait_info_s=0.2)
    time.sleep(0.3)
    st = src.status()
    src.close()
    assert st.frames == 0 and "cannot open" in st.message


def test_probe_finds_a_board_on_a_port(emulator, tmp_path):
    from robopatient.sources.serial_source import probe_port
    emu = emulator("--rate", "80")
    assert probe_port(emu.pty, 500_000)
    other = tmp_path / "not-a-board"
    assert not probe_port(str(other), 500_000)


def test_saturated_channel_is_flagged(emulator, drain):
    emu = emulator("--rate", "80")
    src = _source(emu.pty)
    src.start()
    try:
        emu.send("saturate 2")
        blocks = drain(src, 0.4)
    finally:
        st = src.status()
        src.close()
    raw = RawBlock.concat(blocks)
    assert st.saturated == [False, True, False, False]
    assert raw.values[-1, 1] == 2**23 - 1
