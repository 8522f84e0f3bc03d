"""`robopatient analyze PATH... --out DIR [--json]`: an HTML report with PNG figures and CSV
tables from reference-format folders, session folders and teaching exam folders (a per-trainee
table: analysis.teaching; their figures: analysis.teaching_figures); report.py writes it.
summary.json (and --json) lists every figure written.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from robopatient import files
from robopatient.analysis.loading import LoadError, load_paths
from robopatient.analysis.report import write_report
from robopatient.analysis.summary import headline, summarise
from robopatient.analysis.teaching import exam_details, find_exams, has_study_data, trainee_rows
from robopatient.config import ConfigError, load_config
from robopatient.errors import InputError
from robopatient.reference_format import ReferenceFormatError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="+", metavar="PATH",
                        help="folders to search for sessions (reference-format voice folders "
                             "with 'S<k> Exp T<n>.txt', session folders with session.json) and "
                             "teaching exams (folders with exam.json)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the report")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--force", action="store_true",
                        help="write into a non-empty --out folder (files of the same name are replaced)")
    parser.add_argument("--config", metavar="TOML", help="configuration file ([analysis] section)")
    parser.add_argument("--lenient", action="store_true",
                        help="report a missing or unreadable trace as a warning instead of "
                             "stopping (the trial keeps its answer, without force measures)")


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    out = Path(args.out)
    if out.is_dir() and any(out.iterdir()) and not args.force:
        print(f"robopatient analyze: {out} is not empty: give another --out, or --force to write the report "
              "into it (files of the same name are replaced)", file=sys.stderr)
        return 2
    try:
        config = load_config(args.config)
        skipped: list[str] = []
        exams = find_exams(args.paths, skipped)  # a malformed exam folder is skipped and named
        # a folder of exams only has no study sessions to load
        study_paths = [p for p in args.paths if not exams or has_study_data(p)]
        sessions = load_paths(study_paths, strict=not args.lenient, skipped=skipped) if study_paths else []
    except (ConfigError, LoadError, ReferenceFormatError) as exc:
        print(f"robopatient analyze: {exc}", file=sys.stderr)
        return 2
    teaching = ({"exams": exams, "trainees": trainee_rows(exams),
                 "details": exam_details(exams, config.teaching.pass_mark, skipped)} if exams else None)
    for text in skipped:
        print(f"robopatient analyze: {text}", file=sys.stderr)
    summary = summarise(sessions, config, skipped)
    try:
        report, figure_paths = write_report(summary, out, [str(p) for p in args.paths], teaching)
    except (OSError, InputError) as exc:  # InputError: a table that could not be written, named
        print(f"robopatient analyze: cannot write the report to {out}: {exc}",
              file=sys.stderr)
        return 2
    head = headline(summary) | {"report": str(report),
                                "figures": {name: str(path) for name, path in figure_paths.items()},
                                "elapsed_s": round(time.perf_counter() - start, 3)}
    if teaching:
        head["teaching"] = {"n_exams": len(exams), "n_in_figures": len(teaching["details"]),
                            "trainees": teaching["trainees"],
                            "figures": [name for name in figure_paths if name.startswith("teaching_")]}
    (out / "summary.json").write_text(files.to_json(head, indent=2) + "\n", encoding="utf-8")
    if args.json:
        print(files.to_json(head, indent=2))  # strict JSON: a non-finite measure is null
    else:
        print(f"{report}: {head['n_sessions']} sessions, {head['n_main_trials']} main trials, "
              + (f"{len(exams)} teaching exams, " if exams else "")
              + f"{head['n_excluded_trials']} trials excluded, {len(summary.warnings)} data-quality "
              f"warnings, {head['elapsed_s']:.1f} s")
    return 0
