"""`robopatient learn family --family peaked|lookup --persons N --out DIR`: simulated
participants outside the logistic family of the fitted files (learning/families.py), written as
`robopatient.participant/1` files for `robopatient bench learn --participants DIR`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robopatient import files
from robopatient.learning.families import FAMILIES, family


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--family", choices=FAMILIES, required=True,
                        help="peaked: a preferred sound anywhere, moving with force; lookup: a noisy table")
    parser.add_argument("--persons", type=int, default=6, help="persons, two voices each (default 6)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, metavar="DIR", help="folder to write the files into")


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.persons <= 1000:
        print("robopatient learn family: --persons must be 1..1000", file=sys.stderr)
        return 2
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        for data in family(args.family, args.persons, args.seed):
            (out / f"{data['id']}.{args.family}.json").write_text(files.to_json(data, indent=1, strict=True) + "\n",
                                                                   encoding="utf-8")
    except OSError as exc:
        print(f"robopatient learn family: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"{out}: {2 * args.persons} participants of family {args.family!r} (seed {args.seed})")
    return 0
