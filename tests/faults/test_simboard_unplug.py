"""Unplug and replug of the simulated board (the real firmware image in simavr): the pty vanishes
with the board process, a new board boots on the same path, and `monitor` reconnects by itself."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

pytestmark = [pytest.mark.simboard, pytest.mark.slow]


def test_unplug_and_replug_of_the_simulated_board(sim_board):
    board = sim_board(speed="realtime", name="plate")
    monitor = subprocess.Popen([sys.executable, "-m", "robopatient", "monitor", "--source", "serial", "--port",
                                board.port, "--duration", "12", "--json"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    board.proc.kill()  # the USB cable pulled: the port is gone
    board.proc.wait(10)
    time.sleep(1.5)
    sim_board(speed="realtime", name="plate")  # plugged back: the board boots on the same port
    out, err = monitor.communicate(timeout=90)
    assert monitor.returncode == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    assert s["reconnects"] >= 1 and s["link"] == "connected"
    assert s["gaps_s"] and 1.0 < s["gaps_s"][0] < 6.0
    assert s["crc_errors"] == 0 and s["seq_gaps"] == 0  # a reboot restarts the sequence: no false gaps
    assert s["frames"] > 80 * 5  # data before and after the replug
