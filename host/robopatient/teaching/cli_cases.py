"""`robopatient teach cases`: the shipped clinical cases, one line each with the signs each models;
`--json` as a list of {name, title, signs, ...}; `--sources` every case's sources, each sign's
source and every judgement call (and the teaching settings' defaults with their reasons)."""

from __future__ import annotations

import argparse
import dataclasses

from robopatient import files


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="a list of {name, title, summary, signs, tender_regions, history, file}")
    parser.add_argument("--sources", action="store_true",
                        help="where each case's findings and signs come from, and its judgement calls")


def _as_json(case) -> dict:
    h = case.history
    return {"name": case.name, "title": case.title, "summary": case.summary, "signs": list(case.signs),
            "tender_regions": list(case.tender_regions), "rebound": case.rebound is not None,
            "rest_pain": case.rest is not None, "history": dataclasses.asdict(h) if h else None,
            "source": case.source, "judgement": list(case.judgement), "file": case.file}


def sources_text(cases) -> str:
    from robopatient.config import TeachingConfig
    lines = []
    for c in cases.values():
        lines += [f"{c.name}: {c.title}", f"  source: {c.source or '(none given)'}"]
        for sign, models, source in c.sign_sources():
            lines.append(f"  sign {sign}: {models or '(not described)'} - source: {source or '(none given)'}")
        lines += [f"  judgement call: {j}" for j in c.judgement]
    lines.append("[teaching] defaults:")
    defaults = TeachingConfig()
    for f in dataclasses.fields(TeachingConfig):
        value = getattr(defaults, f.name)
        if not dataclasses.is_dataclass(value):
            lines.append(f"  {f.name} = {value!r}: {f.metadata['help']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from robopatient.teaching.cases import shipped_cases
    cases = shipped_cases()
    if args.json:
        print(files.to_json([_as_json(c) for c in cases.values()], indent=1))
        return 0
    if args.sources:
        print(sources_text(cases))
        return 0
    width = max(len(n) for n in cases)
    for c in cases.values():
        signs = f" [signs: {', '.join(c.signs)}]" if c.signs else ""
        print(f"{c.name:<{width}}  {c.title}: {c.summary}{signs}")
    return 0
