"""`robopatient monitor`: live per-cell force, total, centre of pressure, rate, drops and errors.

Runs for hours at 1 kHz, so it keeps running statistics, never the samples. A port that cannot be
opened, or a link that delivers no frames, is exit 2 with the port and the reason.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from robopatient import files
from robopatient.config import load_config
from robopatient.errors import RobopatientError
from robopatient.signal import make_pipeline
from robopatient.sources import REPLAY_PATH_HELP, SOURCE_NAMES, SourceUnavailable, ensure_open, open_source

SILENT_WARNING_S = 2.0  # without frames this long, say so on the status line


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--source", choices=SOURCE_NAMES, help="default: from the config (emulator)")
    p.add_argument("--port", help="serial port (default: find the board)")
    p.add_argument("--path", help=REPLAY_PATH_HELP)
    p.add_argument("--profile", default="press:15:4", help="emulator force profile (see `emulate`)")
    p.add_argument("--config", help="TOML configuration file")
    p.add_argument("--duration", type=float, default=0.0, help="run S seconds, then print a summary")
    p.add_argument("--tare", action="store_true", help="tare on the first 2 s (the plate must be unloaded)")
    p.add_argument("--json", action="store_true", help="with --duration: print one JSON object")


def _line(force, status) -> str:
    cells = " ".join(f"{v:6.2f}" for v in force.cells_filtered_n[-1])
    cop = force.cop_mm[-1]
    cop_s = "   -  ,   -  " if np.isnan(cop).any() else f"{cop[0]:6.1f},{cop[1]:6.1f}"
    faults = "".join("F" if f else "." for f in status.faults)
    return (f"cells N [{cells}]  total {force.filtered_n[-1]:6.2f} N  CoP mm ({cop_s})  "
            f"rate {status.rate_hz:6.1f}/{status.configured_rate_hz:.0f} Hz  gaps {status.seq_gaps}  "
            f"crc {status.crc_errors}  framing {status.framing_errors}  faults {faults}  {status.state.value}")


class RunningStats:
    """Count, mean and maximum of the total force and the device-time span, in constant memory."""

    def __init__(self) -> None:
        self.frames = 0
        self.total_sum = 0.0
        self.total_max = -np.inf
        self.t_first: float | None = None
        self.t_last: float | None = None

    def add(self, total_n: np.ndarray, t_device_s: np.ndarray) -> None:
        if not len(total_n):
            return
        self.frames += len(total_n)
        self.total_sum += float(np.sum(total_n))
        self.total_max = max(self.total_max, float(np.max(total_n)))
        if self.t_first is None:
            self.t_first = float(t_device_s[0])
        self.t_last = float(t_device_s[-1])

    def rate_hz(self) -> float:
        """Measured on the device clock: frames queued while connecting do not inflate it."""
        span = (self.t_last - self.t_first) if self.frames > 1 and self.t_first is not None \
            and self.t_last is not None else 0.0
        return (self.frames - 1) / span if span > 0 else 0.0

    def mean(self) -> float | None:
        return round(self.total_sum / self.frames, 4) if self.frames else None

    def maximum(self) -> float | None:
        return round(self.total_max, 4) if self.frames else None


def run(args: argparse.Namespace) -> int:
    try:
        config = load_config(args.config)
        profile = None
        if (args.source or config.acquisition.source) == "emulator":
            from robopatient.sources.emulator.profiles import parse_profile
            profile = parse_profile(args.profile)
        source = open_source(config, args.source, port=args.port, path=args.path, profile=profile)
        source.start()
    except (RobopatientError, OSError, RuntimeError) as exc:  # ConfigError among them
        print(f"robopatient monitor: {exc}", file=sys.stderr)
        return 2
    try:
        ensure_open(source)
    except SourceUnavailable as exc:
        source.close()
        print(f"robopatient monitor: {exc}", file=sys.stderr)
        return 2
    from robopatient.records.lsl import open_streams, tapped_pipeline

    try:
        streams = open_streams(config, source, "monitor")  # [records.lsl]: the force stream; None when off
    except (OSError, RuntimeError) as exc:
        source.close()
        print(f"robopatient monitor: LSL: {exc}", file=sys.stderr)
        return 2
    pipeline = tapped_pipeline(config, source, streams) if streams else make_pipeline(config, source)
    if args.tare:
        pipeline.start_tare()
    stats = RunningStats()
    t0 = time.monotonic()
    last_print = last_frame = t0
    interactive = sys.stdout.isatty() and not args.json
    try:
        while args.duration <= 0 or time.monotonic() - t0 < args.duration:
            raw = source.read(timeout=0.1)
            now = time.monotonic()
            if raw is None:
                finished = getattr(source, "finished", None)  # a replay that reached its end
                if finished is not None and finished.is_set():
                    break
                if not args.json and now - last_frame > SILENT_WARNING_S and now - last_print > 1.0:
                    last_print = now
                    print(_silent_line(source.status(), now - last_frame), file=sys.stderr, flush=True)
                continue
            last_frame = now
            force = pipeline.process(raw)
            stats.add(force.filtered_n, force.t_device_s)
            if not args.json and now - last_print > 0.25:
                last_print = now
                print(("\r" if interactive else "") + _line(force, source.status()),
                      end="" if interactive else "\n", flush=True)
    finally:
        status = source.status()
        elapsed = time.monotonic() - t0
        source.close()
    summary = {
        "source": status.name, "frames": stats.frames, "duration_s": round(elapsed, 3),
        "rate_hz": round(stats.rate_hz(), 3),
        "configured_rate_hz": status.configured_rate_hz, "seq_gaps": status.seq_gaps,
        "crc_errors": status.crc_errors, "framing_errors": status.framing_errors,
        "reconnects": status.reconnects, "gaps_s": [round(g, 3) for g in status.gaps_s],
        "faults": status.faults, "mean_total_n": stats.mean(), "max_total_n": stats.maximum(),
        "link": status.state.value,
    }
    if args.json:
        print(files.to_json(summary))
    else:
        print("\n" + " ".join(f"{k}={v}" for k, v in summary.items()))
    if stats.frames == 0:
        print(f"robopatient monitor: {_silent_line(status, elapsed)}", file=sys.stderr)
        return 2
    return 0


def _silent_line(status, seconds: float) -> str:
    why = f" ({status.message})" if status.message else ""
    return (f"{status.name}: no frames for {seconds:.1f} s, link {status.state.value}{why}; "
            "is a Robopatient board on this port, and not in use by another program?")
