"""`robopatient teach profile`: a study session's learned mappings as voice profile files.

    robopatient teach profile --from SESSION_DIR --out DIR [--voices male,female]

Writes `<DIR>/<voice>.json` (schema robopatient.voice_profile/1) per voice; point
`teaching.profiles` at them to voice the teaching patient with the sounds that participant
judged to fit.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="session", required=True, help="a study session folder")
    parser.add_argument("--out", required=True, help="folder for the profile files")
    parser.add_argument("--voice", "--voices", dest="voices", metavar="VOICES",
                        help="comma-separated (default: every voice of the session; --voices: the old spelling)")


def run(args: argparse.Namespace) -> int:
    from robopatient.records.errors import RecordError
    from robopatient.records.folders import safe_name
    from robopatient.session import logs
    from robopatient.teaching.voice_profile import ProfileError, profile_from_study_session, write_profile
    try:
        meta = logs.read_meta(args.session)
        voices = args.voices.split(",") if args.voices else list(meta.get("voices", []))
        profiles = [profile_from_study_session(args.session, v) for v in voices]
    except (RecordError, ProfileError, ValueError) as exc:
        print(f"robopatient teach profile: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for p in profiles:
        path = out / f"{safe_name(p.voice)}.json"
        write_profile(path, p)
        points = ", ".join(f"pain {q.pain:g}: amp {q.amplitude:.3g} pitch {q.pitch:.3g}" for q in p.points)
        print(f"PROFILE {path}  {p.voice}: {points}")
    return 0
