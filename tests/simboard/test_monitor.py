"""`robopatient monitor --source serial --port <pty> --duration 20 --json`
against the simulated board in real time reports no sequence gaps and no CRC errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.simboard, pytest.mark.slow]


def test_monitor_on_the_simulated_board_in_real_time(sim_board, test_output):
    board = sim_board(speed="realtime")
    before = board.stats()
    run = subprocess.run([sys.executable, "-m", "robopatient", "monitor", "--source", "serial", "--port",
                          board.port, "--duration", "20", "--json"],
                         capture_output=True, text=True, timeout=90)
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout.strip().splitlines()[-1])
    (test_output / "simboard-monitor.json").write_text(json.dumps(summary, indent=1))
    assert summary["seq_gaps"] == 0 and summary["crc_errors"] == 0 and summary["framing_errors"] == 0
    assert summary["reconnects"] == 0 and summary["faults"] == [False] * 4
    assert summary["configured_rate_hz"] == 80
    # Every sample the board made while the monitor listened arrived. (On a loaded machine the
    # simulation may fall behind the wall clock: count in simulated time.)
    stats = board.stats()
    simulated = stats["sim_s"] - before["sim_s"]
    assert summary["frames"] >= 0.9 * 80 * (min(simulated, summary["duration_s"]) - 1.0)
    assert stats["sim_s"] <= stats["wall_s"] + 0.05  # real time: never ahead of the clock
