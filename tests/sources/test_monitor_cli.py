"""`robopatient monitor` and `robopatient bench ingest` as a user runs them."""

import json
import subprocess
import sys

import pytest

from robopatient.sources import cli_bench

KEYS = {"frames", "duration_s", "rate_hz", "seq_gaps", "crc_errors", "framing_errors", "mean_total_n", "max_total_n"}


def _monitor(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", "monitor", *args], capture_output=True,
                          text=True, timeout=60)


@pytest.mark.realtime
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


@pytest.mark.realtime
def test_monitor_memory_does_not_grow_with_the_run_length(monkeypatch):
    """Running statistics, not the samples: a 4 s run at 1 kHz peaks no higher than a 1 s run."""
    import argparse
    import tracemalloc

    from robopatient.sources import cli_monitor as monitor

    def peak(seconds: float) -> int:
        parser = argparse.ArgumentParser()
        monitor.add_arguments(parser)
        args = parser.parse_args(["--source", "emulator", "--duration", str(seconds), "--json"])
        tracemalloc.start()
        try:
            assert monitor.run(args) == 0
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    cfg = monitor.load_config
    monkeypatch.setattr(monitor, "load_config", lambda path: _at_1khz(cfg(path)))
    peak(0.3)  # imports and first-use caches
    short, long = peak(1.0), peak(4.0)
    # Keeping the samples adds ~3000 frames x (2 arrays per block) here: well over 150 kB.
    assert long - short < 150_000, (short, long)


def _at_1khz(config):
    import dataclasses
    acq = config.acquisition
    return dataclasses.replace(config, acquisition=dataclasses.replace(
        acq, emulator=dataclasses.replace(acq.emulator, rate_hz=1000.0)))


def test_ingest_throughput_is_far_above_the_stream_rate():
    # Generous bound (the benchmark shows the real number): 10x the fastest stream.
    assert cli_bench.throughput(n_frames=20_000, runs=1) > 10_000


def test_ingest_latency_on_a_pty_is_small():
    lat = cli_bench.latency(n=100, period_s=0.0125)
    assert len(lat) == 100
    assert sorted(lat)[50] < 20.0  # ms; the benchmark reports the real median
