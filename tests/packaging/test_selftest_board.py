"""The board checks (link, rate, diagnostics): pass on a healthy emulator, fail with a remedy on
each fault the emulator can inject, on a missing board and on a faulty board behind a real pty."""

from __future__ import annotations

import pytest

from robopatient.protocol import PROTOCOL_VERSION, CalStatus, Diag, Info, fields_of
from robopatient.selftest import checks
from robopatient.sources import LinkState, SourceStatus
from robopatient.sources.emulator.source import EmulatorSource


def _emulator(config) -> EmulatorSource:
    return EmulatorSource(config.acquisition.emulator)


def _by_name(results):
    return {r.name: r for r in results}


def test_healthy_emulator_passes_all_three(quick_config):
    results = _by_name(checks.check_board(quick_config, "emulator"))
    assert [r.outcome for r in results.values()] == ["PASS"] * 3, results
    assert "80.0 Hz" in results["board rate"].detail
    assert "calibration loaded" in results["board diagnostics"].detail
    assert "board total = sum of cells within" in results["board diagnostics"].detail
    assert all(not r.remedy for r in results.values())


def test_a_board_total_that_is_not_the_sum_of_its_cells_fails_diagnostics(quick_config):
    source = _emulator(quick_config)
    own_total = source.model._total_mn
    source.model._total_mn = lambda counts, status: own_total(counts, status) + 50  # 50 mN off
    diag = _by_name(checks.check_board(quick_config, "emulator", source=source))["board diagnostics"]
    assert diag.outcome == "FAIL"
    assert "the board's total differs from the sum of its cells by up to 0.050 N" in diag.detail
    assert diag.remedy == checks.TOTAL_REMEDY


def test_missing_serial_port_fails_link_with_remedy_and_skips_the_rest(quick_config):
    results = _by_name(checks.check_board(quick_config, "serial", port="/dev/robopatient-no-such-port"))
    link = results["board link"]
    assert link.outcome == "FAIL"
    assert "/dev/robopatient-no-such-port" in link.detail
    assert "Plug the board" in link.remedy and "--port" in link.remedy
    assert results["board rate"].outcome == "SKIP"
    assert results["board diagnostics"].outcome == "SKIP"


def test_no_board_found_anywhere_fails_link(quick_config, monkeypatch):
    # No --port and none in the config: the serial source searches every port for the board.
    from serial.tools import list_ports
    monkeypatch.setattr(list_ports, "comports", lambda: [])  # a PC with no serial ports at all
    link = _by_name(checks.check_board(quick_config, "serial"))["board link"]
    assert link.outcome == "FAIL"
    assert "no Robopatient board found" in link.detail
    assert link.remedy == checks.LINK_REMEDY["serial"]


def test_nidaq_without_driver_fails_link_with_its_own_remedy(quick_config):
    link = _by_name(checks.check_board(quick_config, "nidaq"))["board link"]
    assert link.outcome == "FAIL"
    assert "NI-DAQmx" in link.detail
    assert link.remedy == checks.LINK_REMEDY["nidaq"]


@pytest.mark.parametrize("board_version, fix", [(PROTOCOL_VERSION - 1, "update the board's firmware"),
                                                 (PROTOCOL_VERSION + 1, "update this program")])
def test_a_board_of_another_protocol_fails_link_naming_both_versions(quick_config, board_version, fix):
    source = _emulator(quick_config)
    source.model.protocol_version = board_version  # e.g. firmware from before the last protocol change
    results = _by_name(checks.check_board(quick_config, "emulator", source=source))
    link = results["board link"]
    assert link.outcome == "FAIL"
    assert (f"the board's firmware speaks protocol {board_version}, this program protocol "
            f"{PROTOCOL_VERSION}: {fix}") in link.detail
    assert link.remedy == checks.FIRMWARE_REMEDY
    assert results["board rate"].outcome == "SKIP"


def test_dead_cell_fails_diagnostics(quick_config):
    source = _emulator(quick_config)
    source.model.dead_channel(1)  # cell 2's HX711 never becomes ready
    results = _by_name(checks.check_board(quick_config, "emulator", source=source))
    diag = results["board diagnostics"]
    assert diag.outcome == "FAIL"
    assert "cell 2 not responding" in diag.detail
    assert "cell 1" not in diag.detail
    assert diag.remedy == checks.CELL_REMEDY
    assert results["board link"].outcome == "PASS"


def test_saturated_cell_fails_diagnostics(quick_config):
    source = _emulator(quick_config)
    source.model.faults.saturate_channels.add(3)
    diag = _by_name(checks.check_board(quick_config, "emulator", source=source))["board diagnostics"]
    assert diag.outcome == "FAIL"
    assert "cell 4 saturated" in diag.detail
    assert diag.remedy == checks.SATURATION_REMEDY


def test_a_cell_out_of_step_fails_diagnostics(quick_config):
    source = _emulator(quick_config)
    source.model.faults.desync_channels.add(2)
    diag = _by_name(checks.check_board(quick_config, "emulator", source=source))["board diagnostics"]
    assert diag.outcome == "FAIL"
    assert "cell 3 out of step in" in diag.detail and "gain pulses" in diag.detail
    assert "cell 1" not in diag.detail
    assert diag.remedy == checks.CELL_REMEDY


def test_uncalibrated_board_fails_diagnostics(quick_config):
    source = _emulator(quick_config)
    source.model.eeprom = None  # blank EEPROM: the board boots with default scales
    diag = _by_name(checks.check_board(quick_config, "emulator", source=source))["board diagnostics"]
    assert diag.outcome == "FAIL"
    assert "calibration blank" in diag.detail
    assert diag.remedy == checks.CALIBRATION_REMEDY


def test_dropped_and_corrupted_frames_fail_rate(quick_config):
    source = _emulator(quick_config)
    source.model.faults.drop_next = 5
    source.model.faults.corrupt_next = 2
    rate = _by_name(checks.check_board(quick_config, "emulator", source=source))["board rate"]
    assert rate.outcome == "FAIL"
    assert "dropped frames" in rate.detail and "CRC errors" in rate.detail
    assert rate.remedy == checks.RATE_REMEDY


def _reading(samples: int, span_s: float, configured: float = 80.0, **status) -> checks.BoardReading:
    st = SourceStatus("serial:/dev/ttyUSB0", state=LinkState.CONNECTED, configured_rate_hz=configured, **status)
    return checks.BoardReading("serial", st, samples=samples, device_span_s=span_s, duration_s=span_s,
                                 framed=True)


def test_rate_judged_against_the_configured_rate():
    assert checks.judge_rate(_reading(161, 2.0), 0.05).outcome == "PASS"  # 80 Hz
    slow = checks.judge_rate(_reading(101, 2.0), 0.05)  # 50 Hz: a board stuck at a lower rate
    assert slow.outcome == "FAIL"
    assert "50.0 Hz measured, 80 Hz configured" in slow.detail
    assert checks.judge_rate(_reading(101, 2.0), 0.5).outcome == "PASS"  # within a wide tolerance


def test_reconnects_fail_rate():
    r = checks.judge_rate(_reading(161, 2.0, reconnects=1), 0.05)
    assert r.outcome == "FAIL" and "1 reconnects" in r.detail


def test_missing_diag_report_fails():
    r = checks.judge_diagnostics(_reading(161, 2.0))  # connected, samples, but no DIAG frame
    assert r.outcome == "FAIL" and "no DIAG report" in r.detail and "firmware" in r.remedy


CALIBRATED = fields_of(Info(cal_status=CalStatus.LOADED))


def _diag(**fields) -> dict:
    """A DIAG report as the source keeps it (the decoded frame's fields)."""
    return fields_of(Diag(rate_dhz=(800,) * 4, **fields))


def test_healthy_diag_report_passes():
    r = checks.judge_diagnostics(_reading(161, 2.0, diag=_diag(uptime_s=9), info=CALIBRATED))
    assert r.outcome == "PASS" and "up 9 s" in r.detail


@pytest.mark.parametrize("cause, word", [(4, "brown-out"), (8, "watchdog")])
def test_brownout_or_watchdog_reset_fails_diagnostics(cause, word):
    r = checks.judge_diagnostics(_reading(161, 2.0, diag=_diag(reset_cause=cause), info=CALIBRATED))
    assert r.outcome == "FAIL" and word in r.detail and r.remedy == checks.POWER_REMEDY


def test_corrupted_commands_fail_diagnostics():
    r = checks.judge_diagnostics(_reading(161, 2.0, diag=_diag(rx_errors=3), info=CALIBRATED))
    assert r.outcome == "FAIL" and "3 corrupted commands" in r.detail


@pytest.mark.realtime
def test_faulty_board_on_a_real_pty_through_the_cli(emulator, quick_toml, selftest_json):
    """The whole path a lab uses: the serial source on a port, a cell dead, exit code 1."""
    board = emulator()
    assert board.send("dead 3").startswith("OK")
    rc, results, out = selftest_json("--source", "serial", "--port", board.pty, "--audio", "none",
                                     "--display", "offscreen", "--config", str(quick_toml))
    assert rc == 1, out.stderr
    assert results["board link"]["outcome"] == "PASS"
    assert results["board rate"]["outcome"] == "PASS"
    assert results["board diagnostics"]["outcome"] == "FAIL"
    assert "cell 3 not responding" in results["board diagnostics"]["detail"]
    assert results["board diagnostics"]["remedy"] == checks.CELL_REMEDY


def test_replay_without_a_trace_fails_link_with_its_remedy(quick_config):
    link = _by_name(checks.check_board(quick_config, "replay"))["board link"]
    assert link.outcome == "FAIL" and "--path" in link.detail
    assert link.remedy == checks.LINK_REMEDY["replay"]


def test_replay_of_a_study_trace_passes_and_skips_board_diagnostics(quick_config, study_data):
    trace = study_data / "S4" / "Male" / "T18 S4.txt"
    results = _by_name(checks.check_board(quick_config, "replay", path=str(trace)))
    assert results["board link"].outcome == "PASS", results
    assert results["board rate"].outcome == "PASS", results  # the study's 1 kHz, replayed in real time
    assert "1000" in results["board rate"].detail
    assert results["board diagnostics"].outcome == "SKIP"
