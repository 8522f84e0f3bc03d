"""`robopatient learn prior --from PATH... --out PRIOR`: a population prior from study data.

PATH may be participant model files (`robopatient.participant/1`) or folders of them, the
reference study's logs (a study root, a participant folder `S<k>` or a voice folder; the
familiarisation folders `*_Pilot` are left out), or the project's own session folders (any
folder holding `session.json`; main-phase answered trials only). Each person and voice becomes
one member of the prior (file format: learning/prior.py). The command lives with the sessions
because reading study logs is theirs; what a prior is and how agents use it is learning's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robopatient.answers import Answer
from robopatient.config import load_config
from robopatient.errors import RobopatientError
from robopatient.learning.participants import load_participant
from robopatient.learning.prior import (
    Member,
    build_prior,
    member_from_answers,
    member_from_participant,
    save_prior,
)
from robopatient.learning.simulate import STUDY_TARGETS_N
from robopatient.reference_format import read_table
from robopatient.session import logs
from robopatient.session.schedule import MAIN

Grid = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="sources", nargs="+", required=True, metavar="PATH",
                        help="participant files or folders, reference-format study logs, session folders")
    parser.add_argument("--out", required=True, metavar="PRIOR", help="the prior file to write (JSON)")
    parser.add_argument("--config", help="TOML file: its [learning] grid (amplitudes, pitches) is used "
                                         "when no participant file gives one")


def _is_participant_file(path: Path) -> bool:
    try:
        from robopatient import files
        return str(files.read_json(path, "participant").get("schema", "")).startswith("robopatient.participant/")
    except (RobopatientError, AttributeError):  # files.InputError included: not a participant file
        return False


def find_sources(paths: list[str]) -> tuple[list[Path], list[Path], list[Path]]:
    """(participant files, reference-format experiment tables, session folders) under `paths`."""
    files: list[Path] = []
    tables: list[Path] = []
    sessions: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"{p}: no such file or folder")
        if p.is_file():
            (files if p.suffix == ".json" else tables).append(p)
            continue
        files += [f for f in sorted(p.rglob("*.json")) if f.name != logs.META and _is_participant_file(f)]
        tables += [t for t in sorted(p.rglob("S* Exp T*.txt")) if not t.parent.name.endswith("_Pilot")]
        sessions += sorted(m.parent for m in p.rglob(logs.META))
    return files, tables, sessions


def reference_member(table: Path, grid: Grid) -> Member:
    rows = read_table(table)
    person, voice = table.parent.parent.name, table.parent.name
    return member_from_answers(person, voice, [f"{person}/{voice}/{table.name}"],
                               [(r.target_n, r.amplitude, r.pitch, r.choice) for r in rows], grid)


def session_members(folder: Path, grid: Grid) -> list[Member]:
    meta = logs.read_meta(folder)
    rows = [r for r in logs.committed_rows(folder) if r["phase"] == MAIN and r["amplitude"] and r["pitch"]]
    members = []
    for voice in dict.fromkeys(r["voice"] for r in rows):
        mine = [(float(r["target_n"]), float(r["amplitude"]), float(r["pitch"]), Answer.parse(r["answer"]))
                for r in rows if r["voice"] == voice]
        members.append(member_from_answers(str(meta["participant"]), voice, [f"{folder.name}:{voice}"], mine, grid))
    return members


def run(args: argparse.Namespace) -> int:
    def fail(message: str) -> int:
        print(f"robopatient learn prior: {message}", file=sys.stderr)
        return 2
    try:
        learning = load_config(args.config).learning
        files, tables, sessions = find_sources(args.sources)
        if not (files or tables or sessions):
            return fail(f"no participant files, study logs or session folders in {' '.join(args.sources)}")
        models = [load_participant(f) for f in files]
        grid: Grid = ((models[0].forces_n, models[0].amplitudes, models[0].pitches) if models else
                      (tuple(STUDY_TARGETS_N), tuple(learning.amplitudes), tuple(learning.pitches)))
        members = [member_from_participant(m) for m in models]
        members += [reference_member(t, grid) for t in tables]
        members += [m for folder in sessions for m in session_members(folder, grid)]
        prior = build_prior(members, grid)
        digest = save_prior(prior, args.out)
    except (RobopatientError, OSError) as exc:  # Config, Participant/PriorFile, ReferenceFormat, Record errors
        return fail(str(exc))
    print(f"{args.out}: {len(prior.members)} members ({len(prior.persons)} persons: {', '.join(prior.persons)}) "
          f"from {len(files)} participant files, {len(tables)} study tables, {len(sessions)} session folders; "
          f"sha256 {digest}")
    return 0
