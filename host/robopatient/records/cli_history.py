"""`robopatient teach history`: each trainee's exams over time and the checklist items they miss most.

    robopatient teach history [--data-dir DIR] [--trainee ID] [--since DATE] [--json] [--rebuild]

Per trainee: exams oldest first with date, case, verdict, score and the items missed; then the
items missed in more than one exam, most often first. The index is brought up to date from the
exam folders first (only new or changed folders are read); `--rebuild` reads them all again.
"""

from __future__ import annotations

import argparse
import sys
from datetime import date

from robopatient import files
from robopatient.config import load_config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data-dir", help="the exams' data folder (default: teaching.data_dir)")
    parser.add_argument("--config", help="TOML config file")
    parser.add_argument("--trainee", help="only this trainee id")
    parser.add_argument("--since", help="only exams on or after this date (YYYY-MM-DD)")
    parser.add_argument("--json", action="store_true", help="one JSON object")
    parser.add_argument("--rebuild", action="store_true", help="read every exam folder again")


def run(args: argparse.Namespace) -> int:
    from robopatient.records.trainee_index import TraineeIndex

    data_dir = args.data_dir or load_config(args.config).teaching.data_dir  # ConfigError: exit 2 (cli.main)
    try:
        since = date.fromisoformat(args.since).isoformat() if args.since else None
    except ValueError:  # the one parse of --since; nothing else in this try
        print(f"robopatient teach history: --since {args.since!r}: expected a date YYYY-MM-DD", file=sys.stderr)
        return 2
    try:
        with TraineeIndex(data_dir) as index:
            index.rebuild() if args.rebuild else index.update()
            histories = index.history(args.trainee, since)
    except OSError as exc:
        print(f"robopatient teach history: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(files.to_json({"data_dir": str(data_dir), "trainees": [h.to_dict() for h in histories]}, indent=1))
        return 0
    if not histories:
        print("no exams" + (f" of trainee {args.trainee!r}" if args.trainee else "") + f" in {data_dir}")
        return 0
    for h in histories:
        d = h.to_dict()
        mean = f", mean score {d['mean_score']:.0f}" if d["mean_score"] is not None else ""
        print(f"{h.trainee or '(no trainee id)'}: {len(h.exams)} exams, {d['finished']} finished, "
              f"{d['passed']} passed{mean}")
        for e in h.exams:
            score = f"{e.score:5.1f}" if e.score is not None else "    -"
            verdict = e.verdict or ("?" if e.status == "finished" else e.status)
            missed = ", ".join(m.id + ("!" if m.critical else "") for m in e.missed)
            print(f"  {e.created[:16].replace('T', ' '):16}  {e.case:<18} {verdict:<11} {score}"
                  + (f"  missed: {missed}" if missed else ""))
        if h.recurring:
            print("  missed most often: " + "; ".join(f"{m.detail} ({n} of {len(h.exams)})" for m, n in h.recurring))
    if any(m.critical for h in histories for e in h.exams for m in e.missed):
        print("(! = a critical item)")
    return 0
