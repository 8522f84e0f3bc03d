"""(a) 60 s of simulated time: no sequence gap, the chips' rate, timestamp jitter, burst timing."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = [pytest.mark.simboard, pytest.mark.slow]


def test_sixty_seconds_without_a_gap_at_the_chips_rate(sim_board, host, test_output):
    board = sim_board("--board-id", "0x52500001")  # as fast as the simulation runs
    src = host.connect(board.port)
    data = host.collect(src, until_device_s=62.5, wall_timeout_s=400)
    status = src.status()
    stats = board.stats()
    t = data.t_device_s
    # From 1 s of board time on: until then the chips settle after power-up, and which of the
    # four is the last to be ready (and so paces the samples) is still changing.
    window = (t >= 1.0) & (t <= 61.0)
    t60 = t[window]
    assert t60[-1] - t60[0] >= 59.9

    # No frame lost or damaged, host side and board side.
    assert status.seq_gaps == 0 and status.crc_errors == 0 and status.framing_errors == 0
    diag = status.diag
    assert diag is not None and diag["uart_overruns"] == 0 and diag["rx_errors"] == 0
    assert diag["fault"] == [0, 0, 0, 0] and diag["saturated"] == [0, 0, 0, 0]
    assert stats["uart"]["tx_corrupted"] == 0 and stats["resets"] == 0

    # Rate: within 1 % of the chips' rate (80 Hz nominal, each chip a few hundred ppm off; a
    # sample needs all four, so the slowest sets the pace).
    rate = (len(t60) - 1) / (t60[-1] - t60[0])
    chip_rates = [c["rate_hz"] for c in stats["chips"]]
    assert abs(rate / host.nominal_rate_hz - 1) < 0.01
    for r in chip_rates:
        assert abs(rate / r - 1) < 0.01
    assert abs(rate / min(chip_rates) - 1) < 0.001
    for dhz in diag["rate_dhz"]:  # the board's own measurement
        assert abs(dhz / 10 / rate - 1) < 0.01

    # Device timestamps between sample frames: one conversion period, jitter of a few us.
    dt_us = np.diff(t60) * 1e6
    period = 1e6 / rate
    jitter = dt_us - period
    assert np.abs(jitter).max() < 200, f"worst deviation {np.abs(jitter).max():.0f} us"
    assert jitter.std() < 50

    # The burst: 25 pulses each, SCK high phases far below the 60 us power-down limit.
    assert stats["bursts"] >= len(t) * 0.99
    assert stats["bursts_not_25_pulses"] == 0 and stats["power_downs"] == 0
    assert stats["sck_high_max_us"] < 5.0
    assert stats["burst_us_mean"] < 200

    # Watchdog armed at 250 ms (WDE, WDP2).
    assert stats["wdtcsr"] & 0x08 and stats["wdtcsr"] & 0x27 == 0x04

    info = status.info
    assert info["fw_version"] == [1, 0, 0] and info["board_id"] == 0x52500001
    assert info["rate_hz"] == 80 and info["channels"] == 4

    report = {
        "samples": int(len(t60)), "simulated_s": round(float(t60[-1] - t60[0]), 3),
        "rate_hz": round(rate, 4), "chip_rates_hz": chip_rates,
        "dt_us": {"mean": round(float(dt_us.mean()), 2), "std": round(float(jitter.std()), 2),
                  "min": round(float(dt_us.min()), 1), "max": round(float(dt_us.max()), 1),
                  "p99_abs_dev": round(float(np.percentile(np.abs(jitter), 99)), 1)},
        "burst_cycles": {"min": stats["burst_cycles_min"], "mean": stats["burst_cycles_mean"],
                         "max": stats["burst_cycles_max"]},
        "burst_us_mean": stats["burst_us_mean"], "sck_high_max_us": stats["sck_high_max_us"],
        "diag_rate_dhz": diag["rate_dhz"], "worst_loop_us": diag["worst_loop_us"],
        "wall_s": stats["wall_s"],
    }
    (test_output / "simboard-timing.json").write_text(json.dumps(report, indent=1))
