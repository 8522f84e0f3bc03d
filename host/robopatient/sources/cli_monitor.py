"""`robopatient monitor`: live per-cell force, total, centre of pressure, rate, drops and errors."""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from robopatient.config import ConfigError, load_config
from robopatient.signal import make_pipeline
from robopatient.sources import SOURCE_NAMES, open_source


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--source", choices=SOURCE_NAMES, help="default: from the config (emulator)")
    p.add_argument("--port", help="serial port (default: find the board)")
    p.add_argument("--path", help="replay: a T<n> S<k>.txt trace or a folder of them")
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


def run(args: argparse.Namespace) -> int:
    try:
        config = load_config(args.config)
        profile = None
        if (args.source or config.acquisition.source) == "emulator":
            from robopatient.sources.emulator.profiles import parse_profile
            profile = parse_profile(args.profile)
        source = open_source(config, args.source, port=args.port, path=args.path, profile=profile)
        source.start()
    except (ConfigError, OSError, ValueError, RuntimeError) as exc:
        print(f"monitor: {exc}", file=sys.stderr)
        return 2
    pipeline = make_pipeline(config, source)
    if args.tare:
        pipeline.start_tare()
    totals: list[np.ndarray] = []
    times: list[np.ndarray] = []
    t0 = time.monotonic()
    last_print = 0.0
    interactive = sys.stdout.isatty() and not args.json
    try:
        while args.duration <= 0 or time.monotonic() - t0 < args.duration:
            raw = source.read(timeout=0.1)
            if raw is None:
                finished = getattr(source, "finished", None)  # a replay that reached its end
                if finished is not None and finished.is_set():
                    break
                continue
            force = pipeline.process(raw)
            totals.append(force.filtered_n)
            times.append(force.t_device_s)
            now = time.monotonic()
            if not args.json and now - last_print > 0.25:
                last_print = now
                print(("\r" if interactive else "") + _line(force, source.status()),
                      end="" if interactive else "\n", flush=True)
    finally:
        status = source.status()
        elapsed = time.monotonic() - t0
        source.close()
    total = np.concatenate(totals) if totals else np.zeros(0)
    t_dev = np.concatenate(times) if times else np.zeros(0)
    # Measured on the device clock: frames queued while connecting do not inflate it.
    span = float(t_dev[-1] - t_dev[0]) if len(t_dev) > 1 else 0.0
    summary = {
        "source": status.name, "frames": int(len(total)), "duration_s": round(elapsed, 3),
        "rate_hz": round((len(total) - 1) / span, 3) if span > 0 else 0.0,
        "configured_rate_hz": status.configured_rate_hz, "seq_gaps": status.seq_gaps,
        "crc_errors": status.crc_errors, "framing_errors": status.framing_errors,
        "reconnects": status.reconnects, "gaps_s": [round(g, 3) for g in status.gaps_s],
        "faults": status.faults, "mean_total_n": round(float(total.mean()), 4) if len(total) else None,
        "max_total_n": round(float(total.max()), 4) if len(total) else None, "link": status.state.value,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print("\n" + " ".join(f"{k}={v}" for k, v in summary.items()))
    return 0
