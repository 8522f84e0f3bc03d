"""`robopatient teach cases`: the shipped clinical cases, one line each (or JSON)."""

from __future__ import annotations

import argparse
import json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="name, title, summary, tender regions, file")


def run(args: argparse.Namespace) -> int:
    from robopatient.teaching.cases import shipped_cases
    cases = shipped_cases()
    if args.json:
        print(json.dumps([{"name": c.name, "title": c.title, "summary": c.summary,
                           "tender_regions": list(c.tender_regions), "rebound": c.rebound is not None,
                           "file": c.source} for c in cases.values()], indent=1))
        return 0
    width = max(len(n) for n in cases)
    for c in cases.values():
        print(f"{c.name:<{width}}  {c.title}: {c.summary}")
    return 0
