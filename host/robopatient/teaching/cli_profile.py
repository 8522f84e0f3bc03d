"""`robopatient teach profile`: a study session's learned mappings as voice profile files.

    robopatient teach profile --from SESSION_DIR --out DIR [--voices male,female]

Writes `<DIR>/<voice>.json` (schema robopatient.voice_profile/1) per voice; point
`teaching.profiles` at them to voice the teaching patient with the sounds that participant
judged to fit.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="session", required=True, help="a study session folder")
    parser.add_argument("--out", required=True, help="folder for the profile files")
    parser.add_argument("--voice", "--voices", dest="voices", metavar="VOICES",
                        help="comma-separated (default: every voice of the session; --voices: the old spelling)")


def run(args: argparse.Namespace) -> int:
    from robopatient.errors import InputError
    from robopatient.records.folders import safe_name
    from robopatient.session import logs
    from robopatient.teaching.voice_profile import profile_from_study_session, write_profile

    # Everything is checked before the first file is written (errors: RobopatientError, exit 2).
    meta = logs.read_meta(args.session)
    voices = args.voices.split(",") if args.voices else list(meta.get("voices", []))
    profiles = [profile_from_study_session(args.session, v) for v in voices]
    out = Path(args.out)
    names = [f"{safe_name(p.voice)}.json" for p in profiles]
    for name in {n for n in names if names.count(n) > 1}:
        clash = [p.voice for p, n in zip(profiles, names) if n == name]
        raise InputError(out / name, f"voices {', '.join(map(repr, clash))} would share this file; give one of them")
    if out.exists() and not out.is_dir():
        raise InputError(out, "exists and is not a folder; --out names the folder for the profile files")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(out, f"cannot create the folder: {exc.strerror or exc}") from exc
    for p, name in zip(profiles, names):
        path = out / name
        write_profile(path, p)
        points = ", ".join(f"pain {q.pain:g}: amp {q.amplitude:.3g} pitch {q.pitch:.3g}" for q in p.points)
        print(f"PROFILE {path}  {p.voice}: {points}")
    return 0
