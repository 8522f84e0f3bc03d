"""`robopatient session export DIR --format reference --out DIR2`: the study's file format.

Writes S<k>/<Voice>[_Pilot]/S<k> Exp T<n>.txt and T<n> S<k>.txt (see session.export). Valid
attempts only; traces are interpolated onto the format's 1 kHz grid (--rate 0: native times).
A non-empty --out is refused (exit 2) unless --force; the export is whole or absent.
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folder", help="the session folder")
    parser.add_argument("--format", choices=("reference",), default="reference", help="output format")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--rate", type=float, default=1000.0, help="trace rate in Hz (0: native samples)")
    parser.add_argument("--subject", type=int, help="k of S<k> (default: the participant's number)")
    parser.add_argument("--force", action="store_true", help="replace a non-empty --out folder whole")


def run(args: argparse.Namespace) -> int:
    from robopatient.records.errors import RecordError
    from robopatient.reference_format import ReferenceFormatError
    from robopatient.session.export import ExportError, export_reference

    try:
        tables = export_reference(args.folder, args.out, rate_hz=args.rate, subject=args.subject,
                                   force=args.force)
    except (RecordError, ExportError, ReferenceFormatError, OSError) as exc:
        print(f"robopatient session export: {exc}", file=sys.stderr)
        return 2
    for path in tables:
        print(path)
    return 0
