"""`robopatient bench soak --minutes N`: the kiosk's session engine for N minutes under faults.

The engine runs the study protocol on the real clock, as the kiosk does, with the emulated board
at 1 kHz, the autopilot pressing and answering, and the wire damaged on purpose: sample frames
dropped and corrupted at random (sources.emulator.faults) and the board unplugged every minute.
At the end it reports the process's resident memory at the start and the end, the frames lost
outside the injected faults (decoder sequence gaps minus the frames the faults removed: must be
0), and the trials lost (trials the engine reported but the folder does not hold intact, or holes
in the committed sequence: must be 0). Exit status 0 when both are 0 and every unplug was
followed by a reconnect, 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

from robopatient import files
from robopatient.verdicts import Target, attach, judge, lines, passed

JUDGED = [  # docs/reliability.md: what a soak must show
    Target("frames_lost_outside_faults", "==", 0, "frames",
           "docs/reliability.md: no frame lost outside the injected faults"),
    Target("trials_lost", "==", 0, "trials", "docs/reliability.md: no trial lost"),
    Target("unplugs_not_reconnected", "==", 0, "", "docs/reliability.md: every unplug reconnected"),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--minutes", type=float, default=20.0, help="how long to run (wall time)")
    parser.add_argument("--rate", type=float, default=1000.0, help="emulated board rate, Hz")
    parser.add_argument("--drop", type=float, default=5e-4, help="probability a sample frame is dropped")
    parser.add_argument("--corrupt", type=float, default=3e-4, help="probability a sample frame is corrupted")
    parser.add_argument("--unplug-every", type=float, default=60.0, metavar="S", help="unplug period, s")
    parser.add_argument("--unplug-s", type=float, default=2.0, metavar="S", help="how long each unplug lasts")
    parser.add_argument("--data-dir", "--out", dest="out", metavar="DIR",
                        help="data folder the session folder is created in (default: a temporary folder; "
                             "--out: the old spelling)")
    parser.add_argument("--config", help="TOML config file (defaults: the study's numbers)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the injected faults")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def rss_mb() -> float:
    """Resident memory of this process now, MB (Linux /proc; elsewhere the peak so far)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, AttributeError):
        import resource
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / (1e6 if sys.platform == "darwin" else 1e3)


def trials_lost(folder: Path, reported: list[tuple[int, int]], plan: list[dict]) -> tuple[int, str]:
    """(number lost, why) comparing the engine's trial events with what the folder holds."""
    from robopatient.session import logs
    rows = logs.read_trials(folder).rows
    try:
        logs.check_rows(folder, rows, plan)  # every row's samples and checkpoint intact, in plan order
    except logs.SessionLogError as exc:
        return max(1, len(reported) - len(rows)), str(exc)
    on_disk = {(int(r["seq"]), int(r["attempt"])) for r in rows}
    missing = [k for k in reported if k not in on_disk]
    valid = sorted(int(r["seq"]) for r in rows if r["valid"] == "1")
    holes = sorted(set(range(1, (valid[-1] if valid else 0) + 1)) - set(valid))
    why = (f"reported but not on disk: {missing[:5]}" if missing else "") + \
          (f" holes in the committed trials: {holes[:5]}" if holes else "")
    return len(missing) + len(holes), why.strip()


def run(args: argparse.Namespace) -> int:
    from robopatient.clock import RealClock
    from robopatient.config import ConfigError, load_config
    from robopatient.progress import progress_bar
    from robopatient.session.autopilot import Autopilot, load_participants
    from robopatient.session.create import new_session
    from robopatient.session.engine import SessionEvent
    from robopatient.sources import open_source
    from robopatient.sources.emulator.faults import FaultyWire
    from robopatient.sources.emulator.source import EmulatorSource

    try:
        config = load_config(args.config)
    except ConfigError as exc:
        print(f"robopatient bench soak: {exc}", file=sys.stderr)
        return 2
    acq = config.acquisition
    config = dataclasses.replace(config, acquisition=dataclasses.replace(
        acq, emulator=dataclasses.replace(acq.emulator, rate_hz=args.rate)),
        audio=dataclasses.replace(config.audio, backend="none"))
    clock = RealClock()
    source = open_source(config, "emulator", clock=clock)
    assert isinstance(source, EmulatorSource)  # the soak injects its faults into the emulator's wire
    wire = FaultyWire(source.transport, p_drop=args.drop, p_corrupt=args.corrupt, seed=args.seed)
    source.transport = wire
    source.start()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="robopatient-soak-"))
    engine = new_session(config, source, "P1", data_dir=out, clock=clock)
    reported: list[tuple[int, int]] = []

    def on_event(ev: SessionEvent) -> None:
        if ev.kind == "trial":
            reported.append((int(ev.data["seq"]), int(ev.data["attempt"])))

    engine.add_listener(on_event)
    pilot = Autopilot(engine, source, load_participants(["parametric"]))
    rss_start = rss_mb()
    t0 = time.monotonic()
    engine.start()
    pilot.start()
    unplugs, next_unplug, next_line = 0, t0 + args.unplug_every, t0 + 60.0
    end = t0 + args.minutes * 60.0
    bar = progress_bar(total=round(args.minutes * 60.0), desc="bench soak", unit="s")
    try:
        while time.monotonic() < end and not engine.wait(0.2):
            now = time.monotonic()
            bar.update(min(int(now - t0), bar.total) - bar.n)
            if now >= next_unplug:
                if now + args.unplug_s + 5.0 < end:  # time left to reconnect before the end
                    source.emulator.unplug(args.unplug_s)
                    unplugs += 1
                next_unplug += args.unplug_every
            if now >= next_line and not args.json:
                next_line += 60.0
                st = source.status()
                print(f"{(now - t0) / 60:5.1f} min: {len(reported)} trials, {st.frames} frames, "
                      f"{st.seq_gaps} gaps, {st.reconnects} reconnects, RSS {rss_mb():.0f} MB", flush=True)
    finally:
        bar.close()
        engine.abort()
        engine.wait(10.0)
        pilot.stop()
        engine.close()
        status = source.status()
        source.close()
    elapsed = time.monotonic() - t0
    from robopatient.session import logs
    lost_trials, why = trials_lost(engine.folder, reported, logs.read_meta(engine.folder)["plan"])
    injected = wire.injected
    lost_frames = status.seq_gaps - injected.dropped - injected.corrupted
    result = {
        "minutes": round(elapsed / 60, 2), "rate_hz": args.rate, "frames": status.frames,
        "rss_start_mb": round(rss_start, 1), "rss_end_mb": round(rss_mb(), 1),
        "dropped_injected": injected.dropped, "corrupted_injected": injected.corrupted,
        "crc_errors": status.crc_errors, "framing_errors": status.framing_errors,
        "seq_gaps": status.seq_gaps, "frames_lost_outside_faults": lost_frames,
        "unplugs": unplugs, "reconnects": status.reconnects, "board_restarts": status.restarts,
        "trials_reported": len(reported), "trials_valid": sum(1 for r in logs.read_trials(engine.folder).rows
                                                              if r["valid"] == "1"),
        "trials_lost": lost_trials, "trials_lost_why": why, "folder": str(engine.folder),
    }
    verdicts = judge({**result, "unplugs_not_reconnected": max(0, unplugs - status.reconnects)}, JUDGED)
    attach(result, verdicts)
    if args.json:
        print(files.to_json(result))
    else:
        print(" ".join(f"{k}={v}" for k, v in result.items() if k not in ("verdicts", "pass")))
        print("\n".join(lines(verdicts)))
    return 1 if not passed(verdicts) else 0  # data lost is a failure with or without --check
