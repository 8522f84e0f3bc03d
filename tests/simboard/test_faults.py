"""(c) a dead chip sets its fault bit and the host reports it; saturation; (d) noise on the UART."""

from __future__ import annotations

import random

import numpy as np
import pytest

from robopatient.protocol import GetDiag, Ping

pytestmark = pytest.mark.simboard


def test_dead_chip_sets_its_fault_bit_and_the_host_reports_it(sim_board, host):
    board = sim_board()
    src = host.connect(board.port)
    host.collect(src, until_device_s=1.0)
    t_dead = board.control("dead 3")["sim_s"]
    data = host.collect(src, until_device_s=t_dead + 1.5)
    t = data.t_device_s
    after = t > t_dead + 0.1  # 4 conversion periods (50 ms) of silence make a FAULT
    assert np.all(data.status[after, 2] == 0x5)  # NOT_READY | FAULT
    assert np.all(data.status[after][:, [0, 1, 3]] == 0)
    assert src.status().faults == [False, False, True, False]
    # The others keep the pace, and nothing was lost.
    late = t > t_dead + 0.5
    rate = (late.sum() - 1) / (t[late][-1] - t[late][0])
    assert abs(rate / 80 - 1) < 0.01
    assert src.status().seq_gaps == 0
    src.command(GetDiag)
    diag = src.status().diag
    assert diag["fault"][2] == 1 and diag["fault"][0] == 0
    assert diag["rate_dhz"][2] == 0 or diag["good"][2] < diag["good"][0]

    t_alive = board.control("alive 3")["sim_s"]
    data = host.collect(src, until_device_s=t_alive + 0.5)
    back = data.t_device_s > t_alive + 0.1
    assert np.all(data.status[back] == 0)
    assert src.status().faults == [False, False, False, False]


def test_saturated_chip_sets_its_bit(sim_board, host):
    board = sim_board()
    src = host.connect(board.port)
    t_sat = board.control("saturate 1")["sim_s"]
    data = host.collect(src, until_device_s=t_sat + 0.5)
    after = data.t_device_s > t_sat + 0.05
    assert np.all(data.status[after, 0] == 0x2)
    assert np.all(data.values[after, 0] == 0x7FFFFF)
    assert src.status().saturated == [True, False, False, False]
    src.command(GetDiag)
    assert src.status().diag["saturated"][0] >= 30


def test_random_bytes_never_stop_the_stream(sim_board, host):
    board = sim_board()
    src = host.connect(board.port)
    t0 = host.device_now(src)
    rng = random.Random(3)
    for _ in range(20):
        board.control("noise-rx 200")                                # noise on the line itself
        src.transport.write(bytes(rng.randrange(256) for _ in range(200)))  # a confused host
        host.collect(src, until_device_s=host.device_now(src) + 0.1)
    data = host.collect(src, until_device_s=host.device_now(src) + 1.0)
    t = data.t_device_s
    rate = (len(t) - 1) / (t[-1] - t[0])
    assert abs(rate / 80 - 1) < 0.02
    status = src.status()
    assert status.seq_gaps == 0 and status.crc_errors == 0 and status.framing_errors == 0
    # Commands still work once a delimiter has ended the garbage (a command sent straight after
    # noise merges with it and is refused as BAD_FRAMING: PROTOCOL.md, "Framing").
    src.transport.write(b"\x00")
    src.command(Ping)
    src.command(GetDiag)
    diag = src.status().diag
    assert diag["rx_errors"] > 10  # the board saw the garbage and dropped it
    assert board.stats()["resets"] == 0
    assert t[-1] - t0 > 2.0


def test_noise_on_the_board_to_host_line_costs_only_the_hit_frames(sim_board, host):
    board = sim_board()
    src = host.connect(board.port)
    host.collect(src, until_device_s=host.device_now(src) + 0.5)
    board.control("corrupt-tx 3")  # one bit flipped in each of the next 3 bytes
    data = host.collect(src, until_device_s=host.device_now(src) + 1.0)
    status = src.status()
    # A flipped bit costs its frame (two if it hit a delimiter or made one): counted, then the
    # stream goes on.
    assert 1 <= status.crc_errors + status.framing_errors <= 6
    assert 1 <= status.seq_gaps <= 6
    assert len(data) > 70


def test_a_chip_out_of_step_sets_desync_and_the_diag_counts_it(sim_board, host):
    # A glitch on the clock line: chip 2 misses the first SCK pulse of each of its next 5 reads,
    # so the firmware's 25th (gain) pulse meets a data bit instead of the high DOUT of a chip in step.
    board = sim_board()
    src = host.connect(board.port)
    host.collect(src, until_device_s=1.0)
    src.command(GetDiag)
    assert src.status().diag["desync"] == [0, 0, 0, 0]
    t_slip = board.control("slip 2 5")["sim_s"]
    data = host.collect(src, until_device_s=t_slip + 1.0)
    desync = (data.status & 0x8) != 0
    assert desync[:, 1].sum() == 5
    assert not desync[:, [0, 2, 3]].any()
    assert not desync[data.t_device_s < t_slip].any()
    src.command(GetDiag)
    assert src.status().diag["desync"] == [0, 5, 0, 0]
    assert board.stats()["chips"][1]["slipped"] == 5
