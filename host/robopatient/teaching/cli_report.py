"""`robopatient teach report EXAM_DIR... --out DIR`: the debrief picture of past exams, as `teach run`
draws it (debrief.png: the map, the force trace, the checklist), one PNG per exam folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robopatient.config import ConfigError, load_config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("exams", nargs="+", metavar="EXAM_DIR",
                        help="exam folders (each with debrief.json), or folders of them")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the pictures (<exam folder>.png)")
    parser.add_argument("--config", help="TOML config file (its [teaching.abdomen] map; default: the shipped one)")


def exam_folders(paths: list[str]) -> list[Path]:
    out: list[Path] = []
    for p in map(Path, paths):
        if (p / "debrief.json").is_file():
            out.append(p)
        elif p.is_dir():
            out += sorted(d for d in p.iterdir() if (d / "debrief.json").is_file() and not d.is_symlink())
    return out


def run(args: argparse.Namespace) -> int:
    from robopatient.teaching.abdomen import AbdomenMap
    from robopatient.teaching.exam_log import load_debrief
    from robopatient.ui.teach.debrief_png import write_debrief_png

    try:
        amap = AbdomenMap.from_config(load_config(args.config).teaching.abdomen)
    except ConfigError as exc:
        print(f"robopatient teach report: {exc}", file=sys.stderr)
        return 2
    folders = exam_folders(args.exams)
    if not folders:
        print(f"robopatient teach report: no exam with a debrief.json in {' '.join(args.exams)}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for folder in folders:
        path = write_debrief_png(load_debrief(folder), amap, out / f"{folder.name}.png")
        print(path)
    return 0
