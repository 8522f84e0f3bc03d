"""`robopatient bench ingest`: decode + pipeline throughput, CPU per second of stream, pty latency.

- throughput: a recorded byte stream of sample frames through the host path (StreamDecoder ->
  RawBlock -> Pipeline) in 4 KiB chunks, median of several runs;
- CPU: `robopatient emulate` in a subprocess on a pty at 80 Hz and at 1 kHz, this process reading
  with the serial source and running the pipeline; CPU seconds used per second of stream;
- latency: a frame written to a pty master -> the block returned by `source.read()`, for an
  80 Hz stream and a 1 kHz stream (where reads are batched every `min_read_interval_s`);
- CPU at 1 kHz is also measured with longer batching (20, 50 ms), to show the trade-off;
- CPU at 80 Hz and 1 kHz with the LSL outlets ([records.lsl]: every block pushed to
  robopatient-force) beside the same measurement without them, and the difference. Unless
  LSLAPICFG is set, liblsl is kept on the loopback interface for this (robopatient.records.lsl).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import threading
import time
import tty

import numpy as np

from robopatient import files
from robopatient.config import Config, SerialConfig
from robopatient.protocol import Sample, encode
from robopatient.signal import Calibration, Pipeline
from robopatient.sources.framed import FramedSource
from robopatient.sources.serial_source import SerialSource
from robopatient.verdicts import Target, attach, exit_status, judge, lines

TARGETS = {"decode_frames_per_s": 50_000, "cpu_fraction_1khz": 0.02, "latency_ms_median": 1.0}
JUDGED = [
    Target("decode_frames_per_s", ">=", TARGETS["decode_frames_per_s"], "frames/s",
           "judgement call: 50x the 1 kHz stream, so decoding is never what limits a loaded PC"),
    Target("cpu_fraction_1khz", "<", TARGETS["cpu_fraction_1khz"], "",
           "judgement call: 2 % of one core for the 1 kHz (NI-DAQ rate) stream, leaving the rest to UI and agent"),
    Target("latency_ms_median", "<", TARGETS["latency_ms_median"], "ms",
           "judgement call: a frame reaches the engine well inside one 80 Hz board period (12.5 ms)"),
]


class _NullTransport:
    def open(self): pass
    def read(self, timeout): return b""
    def write(self, data): pass
    def close(self): pass


def _stream(n: int, rate_hz: float = 1000.0) -> bytes:
    rng = np.random.default_rng(0)
    counts = rng.integers(-50_000, 50_000, size=(n, 4))
    return b"".join(encode(Sample(seq=i & 0xFFFF, t_us=int(i * 1e6 / rate_hz) & 0xFFFFFFFF,
                                  counts=(int(counts[i, 0]), int(counts[i, 1]), int(counts[i, 2]), int(counts[i, 3])),
                                  total_mn=int(i)))
                    for i in range(n))


def throughput(n_frames: int = 100_000, runs: int = 5) -> float:
    data = _stream(n_frames)
    rates = []
    for _ in range(runs):
        src = FramedSource(_NullTransport(), "bench")
        pipe = Pipeline(calibration=Calibration(np.zeros(4), np.full(4, 1 / 2200)))
        got = 0
        t0 = time.perf_counter()
        for i in range(0, len(data), 4096):
            src._handle_bytes(data[i:i + 4096], 0.0)
            raw = src.read(timeout=0)
            if raw is not None:
                got += len(pipe.process(raw))
        rates.append(got / (time.perf_counter() - t0))
        assert got == n_frames, (got, n_frames)
    return statistics.median(rates)


def cpu_per_stream_second(rate_hz: float, seconds: float, min_read_interval_s: float | None = None,
                          lsl: bool = False) -> dict:
    emu = subprocess.Popen([sys.executable, "-m", "robopatient", "emulate", "--rate", str(rate_hz)],
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    config = SerialConfig()
    if min_read_interval_s is not None:
        config = dataclasses.replace(config, min_read_interval_s=min_read_interval_s)
    try:
        assert emu.stdout is not None  # stdout=PIPE
        pty = emu.stdout.readline().split()[1]
        src = SerialSource(config, port=pty)
        src.start()
        pipe = Pipeline(calibration=Calibration.of_source(src))
        streams = None
        if lsl:
            from robopatient.config import LslConfig
            from robopatient.records.lsl import LslStreams
            streams = LslStreams(LslConfig(enabled=True, source_id=f"bench-{os.getpid()}"), "bench", rate_hz)
        frames = 0
        c0, w0 = time.process_time(), time.monotonic()
        while time.monotonic() - w0 < seconds:
            raw = src.read(timeout=0.1)
            if raw is not None:
                block = pipe.process(raw)
                if streams is not None:
                    streams.push_block(block)
                frames += len(block)
        cpu, wall = time.process_time() - c0, time.monotonic() - w0
        gaps = src.status().seq_gaps
        src.close()
    finally:
        emu.kill()
        emu.wait()
    return {"rate_hz": rate_hz, "frames": frames, "cpu_fraction": cpu / wall, "seq_gaps": gaps}


def latency(n: int = 300, period_s: float = 0.005) -> list[float]:
    """Write frames to a pty master every `period_s` (from a thread, each stamped with its
    write time); the latency is the time until `source.read()` returns the frame."""
    master, slave = os.openpty()
    tty.setraw(slave)
    src = SerialSource(SerialConfig(), port=os.ttyname(slave))
    src.start(wait_info_s=0.0)
    os.read(master, 4096)  # the source's GET_INFO and START
    t_base = time.monotonic()

    def writer() -> None:
        for i in range(n):
            t_us = int((time.monotonic() - t_base) * 1e6)
            os.write(master, encode(Sample(seq=i, t_us=t_us, counts=(1, 2, 3, 4))))
            time.sleep(period_s)

    thread = threading.Thread(target=writer)
    thread.start()
    lat: list[float] = []
    try:
        while len(lat) < n and (thread.is_alive() or lat):
            raw = src.read(timeout=0.2)
            if raw is None:
                if not thread.is_alive():
                    break
                continue
            now = time.monotonic() - t_base
            lat.extend(((now - raw.t_device_s) * 1000.0).tolist())
    finally:
        thread.join()
        src.close()
        os.close(master)
        os.close(slave)
    return lat


def _lsl_side_by_side(seconds: float) -> dict:
    """CPU without and with the LSL outlets, measured one after the other at each rate."""
    import tempfile

    try:
        from robopatient.records.lsl import LOOPBACK_CFG
        if "LSLAPICFG" not in os.environ:
            cfg = os.path.join(tempfile.mkdtemp(prefix="bench-lsl-"), "lsl_api.cfg")
            with open(cfg, "w", encoding="ascii") as f:
                f.write(LOOPBACK_CFG)
            os.environ["LSLAPICFG"] = cfg
        import pylsl  # noqa: F401
    except (ImportError, RuntimeError, OSError) as exc:
        return {"lsl": f"unavailable: {exc}"}
    out = {}
    for rate, name in ((80.0, "80hz"), (1000.0, "1khz")):
        without = cpu_per_stream_second(rate, seconds)["cpu_fraction"]
        with_lsl = cpu_per_stream_second(rate, seconds, lsl=True)["cpu_fraction"]
        out[f"cpu_fraction_{name}_no_lsl"] = round(without, 5)
        out[f"cpu_fraction_{name}_lsl"] = round(with_lsl, 5)
        out[f"cpu_lsl_cost_{name}"] = round(with_lsl - without, 5)
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object (with the verdicts)")
    p.add_argument("--seconds", type=float, default=5.0, help="stream seconds per CPU measurement")


def run(args: argparse.Namespace) -> int:
    Config()  # validates the defaults load
    rate = throughput()
    cpu80 = cpu_per_stream_second(80.0, args.seconds)
    cpu1k = cpu_per_stream_second(1000.0, args.seconds)
    cpu1k_batched = {ms: cpu_per_stream_second(1000.0, args.seconds, ms / 1000.0)["cpu_fraction"]
                     for ms in (20, 50)}
    lsl = _lsl_side_by_side(args.seconds)
    lat = latency(period_s=0.0125)  # 80 Hz: the HX711 board
    lat1k = latency(n=2000, period_s=0.001)  # 1 kHz: reads are batched by min_read_interval_s
    result = {
        "decode_frames_per_s": round(rate),
        "cpu_fraction_80hz": round(cpu80["cpu_fraction"], 5),
        "cpu_fraction_1khz": round(cpu1k["cpu_fraction"], 5),
        "cpu_ratio_1khz_to_80hz": round(cpu1k["cpu_fraction"] / max(cpu80["cpu_fraction"], 1e-9), 2),
        "min_read_interval_ms": SerialConfig().min_read_interval_s * 1000,
        **{f"cpu_fraction_1khz_batch_{ms}ms": round(v, 5) for ms, v in cpu1k_batched.items()},
        "seq_gaps_1khz": cpu1k["seq_gaps"],
        "latency_ms_median": round(float(np.median(lat)), 4),
        "latency_ms_p90": round(float(np.percentile(lat, 90)), 4),
        "latency_ms_median_1khz": round(float(np.median(lat1k)), 4),
        "latency_ms_p90_1khz": round(float(np.percentile(lat1k, 90)), 4),
        "decode_vs_target": round(rate / TARGETS["decode_frames_per_s"], 2),
        **lsl,
    }
    verdicts = judge(result, JUDGED)
    attach(result, verdicts)
    if args.json:
        print(files.to_json(result))
    else:
        for k, v in result.items():
            if k not in ("verdicts", "pass"):
                print(f"{k:<32} {v:>12}")
        print("\n".join(["", *lines(verdicts)]))
    return exit_status(verdicts, args)
