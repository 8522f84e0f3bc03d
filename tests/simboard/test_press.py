"""(b) Calibrate with known weights, tare, then a scripted press: the board's total within 0.5 N."""

from __future__ import annotations

import numpy as np
import pytest

from robopatient.protocol import GetInfo, SetScale, Start, Tare
from robopatient.sources.framed import CommandError

pytestmark = pytest.mark.simboard

G = 9.80665
KG = 1.0 * G  # the 1 kg calibration weight of hardware/README.md


def _mean_counts(host, src, cell: int, settle_s: float = 0.2, n: int = 40) -> float:
    t0 = host.device_now(src)
    data = host.collect(src, until_device_s=t0 + settle_s + n / 80 + 0.05)
    keep = data.t_device_s > t0 + settle_s
    return float(np.mean(data.values[keep, cell]))


def test_tare_then_press_gives_the_total_within_half_a_newton(sim_board, host, tmp_path):
    board = sim_board("--noise-n", "0.02")
    src = host.connect(board.port)

    src.command(Tare, timeout=5.0, n_samples=160)  # 2 s at 80 Hz, the reference tare
    src.command(GetInfo)
    offsets = src.status().info["offsets"]
    # The board's tare found the simulated cells' zero-force counts (offsets 8300, -12100, ...).
    assert np.allclose(offsets, [8300, -12100, 5400, -2700], atol=10)

    # Calibration procedure: a known weight on each cell in turn, scale = counts per newton.
    for cell in range(4):
        forces = ["0"] * 4
        forces[cell] = f"{KG:.5f}"
        board.control("force " + " ".join(forces))
        counts = _mean_counts(host, src, cell)
        scale = (counts - offsets[cell]) / KG
        src.command(SetScale, channel=cell, counts_per_n=scale)
    board.control("force 0 0 0 0")
    src.command(GetInfo)
    scales = src.status().info["scales"]
    assert np.allclose(scales, [2180, 2240, 2205, 2195], rtol=0.002)

    # The press: 15 N spread unevenly over the cells, ramped in over 1 s, held 2 s, released.
    press = [2.5, 3.5, 4.0, 5.0]
    script = tmp_path / "press.txt"
    script.write_text("# t  F1 F2 F3 F4 (s, N)\n0 0 0 0 0\n0.5 0 0 0 0\n"
                      f"1.5 {' '.join(map(str, press))}\n3.5 {' '.join(map(str, press))}\n4.0 0 0 0 0\n")
    t_play = board.control(f"play {script}")["sim_s"]
    data = host.collect(src, until_device_s=t_play + 4.6)
    t = data.t_device_s - t_play
    total = data.board_total_n

    hold = (t > 1.6) & (t < 3.4)
    rest_before = (t > 0.05) & (t < 0.45)
    rest_after = t > 4.2
    assert hold.sum() > 130 and rest_before.sum() > 25 and rest_after.sum() > 25
    assert np.all(np.abs(total[hold] - sum(press)) < 0.5), total[hold]
    assert abs(np.mean(total[hold]) - sum(press)) < 0.1
    assert np.all(np.abs(total[rest_before]) < 0.5) and np.all(np.abs(total[rest_after]) < 0.5)
    # The ramp is followed, not stepped: half way up is about half the force.
    mid = (t > 0.95) & (t < 1.05)
    assert abs(np.mean(total[mid]) - sum(press) / 2) < 1.0


def test_refused_commands_get_their_reason_and_the_stream_goes_on(sim_board, host):
    board = sim_board()
    src = host.connect(board.port)
    with pytest.raises(CommandError, match="OUT_OF_RANGE"):
        src.command(Start, rate_hz=200)  # HX711s give 80 samples/s at most
    with pytest.raises(CommandError, match="OUT_OF_RANGE"):
        src.command(Tare, n_samples=0)
    with pytest.raises(CommandError, match="OUT_OF_RANGE"):
        src.command(SetScale, channel=7, counts_per_n=2000.0)
    src.command(Tare, timeout=3.0, n_samples=8)
    t0 = host.device_now(src)
    data = host.collect(src, until_device_s=t0 + 1.0)
    assert 76 <= len(data) <= 84
    assert src.status().seq_gaps == 0
