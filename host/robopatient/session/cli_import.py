"""`robopatient session import SRC --out DIR`: reference-format logs as a session folder.

SRC is a participant folder of the study's format (S<k> with <Voice> and <Voice>_Pilot folders)
or one voice folder. Prints the new session folder.
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("src", help="reference-format participant or voice folder")
    parser.add_argument("--out", required=True, help="data folder to create the session folder in")


def run(args: argparse.Namespace) -> int:
    from robopatient.reference_format import ReferenceFormatError
    from robopatient.session.export import ExportError, import_reference

    try:
        folder = import_reference(args.src, args.out)
    except (ExportError, ReferenceFormatError, OSError) as exc:
        print(f"robopatient session import: {exc}", file=sys.stderr)
        return 2
    print(f"SESSION {folder}")
    return 0
