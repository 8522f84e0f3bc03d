"""`robopatient teach calibrate --from EXAM_DIR... --out FILE.toml`: force bands from an experienced
examiner's exams on this phantom (a light pass, a deep pass, then one limit press; see
robopatient.teaching.calibration). Load the file with `[teaching] calibration = "FILE.toml"`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robopatient import files


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="exams", nargs="+", required=True, metavar="EXAM_DIR",
                        help="exam folders of the examiner, in the order recorded")
    parser.add_argument("--out", required=True, help="the calibration file to write (TOML)")
    parser.add_argument("--config", help="TOML config file (touch_min_n, tap_max_s)")
    parser.add_argument("--json", action="store_true", help="print the calibrated values as JSON")


def run(args: argparse.Namespace) -> int:
    from robopatient.config import ConfigError, load_config
    from robopatient.records.durable import write_atomic
    from robopatient.teaching.calibration import CalibrationError, calibrate, calibration_toml
    try:
        cal = calibrate(args.exams, load_config(args.config).teaching)
        write_atomic(Path(args.out), calibration_toml(cal).encode("utf-8"))
    except (CalibrationError, ConfigError, OSError) as exc:
        print(f"robopatient teach calibrate: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(files.to_json({**cal.values(), "file": args.out}, indent=1))
    else:
        print(f"wrote {args.out}: " + ", ".join(f"{k} = {v:g}" for k, v in cal.values().items()))
    return 0
