"""`robopatient analyze PATH... --out DIR [--json]`: an HTML report with PNG figures and CSV
tables from reference-format folders and session folders (report.py writes it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from robopatient.analysis.loading import LoadError, load_paths
from robopatient.analysis.report import write_report
from robopatient.analysis.summary import headline, summarise
from robopatient.config import ConfigError, load_config
from robopatient.reference_format import ReferenceFormatError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="+", metavar="PATH",
                        help="folders to search for sessions (reference-format voice folders "
                             "with 'S<k> Exp T<n>.txt', or session folders with session.json)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the report")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--config", metavar="TOML", help="configuration file ([analysis] section)")
    parser.add_argument("--lenient", action="store_true",
                        help="report a missing or unreadable trace as a warning instead of "
                             "stopping (the trial keeps its answer, without force measures)")


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    try:
        config = load_config(args.config)
        sessions = load_paths(args.paths, strict=not args.lenient)
    except (ConfigError, LoadError, ReferenceFormatError) as exc:
        print(f"robopatient analyze: error: {exc}", file=sys.stderr)
        return 2
    summary = summarise(sessions, config)
    out = Path(args.out)
    try:
        report = write_report(summary, out, [str(p) for p in args.paths])
    except OSError as exc:
        print(f"robopatient analyze: error: cannot write the report to {out}: {exc}",
              file=sys.stderr)
        return 2
    head = headline(summary) | {"report": str(report),
                                "elapsed_s": round(time.perf_counter() - start, 3)}
    (out / "summary.json").write_text(json.dumps(head, indent=2) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps(head, indent=2))
    else:
        print(f"{report}: {head['n_sessions']} sessions, {head['n_main_trials']} main trials, "
              f"{len(summary.warnings)} data-quality warnings, {head['elapsed_s']:.1f} s")
    return 0
