"""`robopatient teach cohort`: a simulated cohort of novices and experts sits every case.

    robopatient teach cohort --novices 200 --experts 200 --seed 1 --out DIR

Writes DIR/cohort.json (what was drawn, from which distributions, the teaching settings, how
long it took) and DIR/exams.jsonl (one line per trainee and case: group, skills, score, verdict,
the checklist). `robopatient bench teach --cohort DIR` reports the psychometrics. Virtual time:
nothing waits for a clock.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from robopatient import files


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--novices", type=int, default=200, help="novice trainees")
    parser.add_argument("--experts", type=int, default=200, help="expert trainees")
    parser.add_argument("--seed", type=int, default=0, help="seed of the draw (the same seed, the same cohort)")
    parser.add_argument("--out", required=True, help="folder for cohort.json and exams.jsonl (created)")
    parser.add_argument("--cases", help="comma-separated case names or files (default: every shipped case)")
    parser.add_argument("--config", help="TOML config file (its [teaching] settings judge the exams)")


def run(args: argparse.Namespace) -> int:
    from robopatient.config import ConfigError, config_to_dict, load_config
    from robopatient.progress import progress
    from robopatient.records.durable import write_atomic
    from robopatient.teaching.cases import CaseError, resolve_case, shipped_cases
    from robopatient.teaching.cohort import DISTRIBUTIONS, SCHEMA, run_cohort

    if args.novices < 0 or args.experts < 0 or args.novices + args.experts == 0:
        print("robopatient teach cohort: --novices and --experts: at least one trainee, none negative",
              file=sys.stderr)
        return 2
    try:
        config = load_config(args.config)
        cases = ([resolve_case(n.strip()) for n in args.cases.split(",")] if args.cases
                 else list(shipped_cases().values()))
    except (ConfigError, CaseError) as exc:
        print(f"robopatient teach cohort: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        if (out / "exams.jsonl").exists():
            raise OSError(f"{out} already holds a cohort (exams.jsonl); choose a new --out")
    except OSError as exc:
        print(f"robopatient teach cohort: {exc}", file=sys.stderr)
        return 2
    total = (args.novices + args.experts) * len(cases)
    t0 = time.perf_counter()
    tmp = out / "exams.jsonl.part"
    with open(tmp, "w", encoding="utf-8") as f:
        for row in progress(run_cohort(config, cases, args.novices, args.experts, args.seed), total=total,
                            desc="cohort", unit="exam"):
            f.write(files.to_json(row) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, out / "exams.jsonl")
    elapsed = time.perf_counter() - t0
    meta = {"schema": SCHEMA, "novices": args.novices, "experts": args.experts, "seed": args.seed,
            "cases": [c.name for c in cases], "exams": total, "elapsed_s": round(elapsed, 2),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
            "distributions": DISTRIBUTIONS, "teaching": config_to_dict(config.teaching)}
    write_atomic(out / "cohort.json", (files.to_json(meta, indent=1) + "\n").encode())
    print(f"cohort: {total} exams ({args.novices} novices + {args.experts} experts x {len(cases)} cases) in "
          f"{elapsed:.1f} s -> {out}")
    return 0
