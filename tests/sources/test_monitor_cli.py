"""`robopatient monitor` and `robopatient bench ingest` as a user runs them."""

import json
import subprocess
import sys

from robopatient.sources import cli_bench

KEYS = {"frames", "duration_s", "rate_hz", "seq_gaps", "crc_errors", "framing_errors", "mean_total_n", "max_total_n"}


def _monitor(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", "monitor", *args], capture_output=True,
                          text=True, timeout=60)


def test_monitor_serial_on_the_emulator_pty(emulator):
    emu = emulator("--rate", "80", "--profile", "press:12:2")
    out = _monitor("--source", "serial", "--port", emu.pty, "--duration", "3", "--json")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert KEYS <= summary.keys()
    assert summary["seq_gaps"] == 0 and summary["crc_errors"] == 0
    assert 70 < summary["rate_hz"] < 90
    assert 11.0 < summary["max_total_n"] < 13.5  # the scripted 12 N press, board-calibrated
    assert summary["frames"] > 200


def test_monitor_in_process_emulator_and_a_bad_config(tmp_path):
    out = _monitor("--source", "emulator", "--duration", "1.5", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["frames"] > 80
    bad = tmp_path / "bad.toml"
    bad.write_text("[acquisition]\nsource = 'usb'\n")
    out = _monitor("--config", str(bad), "--duration", "1")
    assert out.returncode == 2 and "acquisition.source" in out.stderr


def test_monitor_serial_without_a_board_says_so():
    out = _monitor("--source", "serial", "--port", "/dev/does-not-exist", "--duration", "0.5", "--json")
    assert out.returncode == 0
    summary = json.loads(out.stdout)
    assert summary["frames"] == 0 and summary["link"] != "connected"


def test_ingest_throughput_is_far_above_the_stream_rate():
    # Generous bound (the benchmark shows the real number): 10x the fastest stream.
    assert cli_bench.throughput(n_frames=20_000, runs=1) > 10_000


def test_ingest_latency_on_a_pty_is_small():
    lat = cli_bench.latency(n=100, period_s=0.0125)
    assert len(lat) == 100
    assert sorted(lat)[50] < 20.0  # ms; the benchmark reports the real median
