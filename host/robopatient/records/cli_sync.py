"""`robopatient records sync`: send the exam records waiting in the outbox to the learning record store.

    robopatient records sync [--data-dir DIR] [--config FILE] [--json]

Adds every ended exam of the data folder that is not yet in the outbox (`.xapi-outbox/` in the
data folder: for `teach run --out DIR`, in DIR), then sends what waits, oldest first, with a
progress bar. Prints how many were sent, how many still wait and how many the LRS refused for
good (kept in `.xapi-outbox/rejected/` with the reason). Exit status 0 when nothing waits, 1 when
some statements still wait (the LRS could not be reached: the message says why), 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys

from robopatient import files
from robopatient.config import ConfigError, load_config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data-dir", help="the exams' data folder (default: teaching.data_dir)")
    parser.add_argument("--config", help="TOML config file with [records.xapi]")
    parser.add_argument("--json", action="store_true", help="one JSON object")


def run(args: argparse.Namespace) -> int:
    from robopatient.progress import progress_bar
    from robopatient.records.outbox import Outbox
    from robopatient.records.xapi import LrsClient

    try:
        config = load_config(args.config)
        xapi = config.records.xapi
        if not xapi.endpoint:
            raise ConfigError("records.xapi.endpoint is not set: no learning record store to send to")
        client = LrsClient.from_config(xapi)
    except ConfigError as exc:
        print(f"robopatient records sync: {exc}", file=sys.stderr)
        return 2
    outbox = Outbox(args.data_dir or config.teaching.data_dir)
    try:
        outbox.collect(xapi)
        with progress_bar(total=len(outbox.waiting()), desc="sending statements", unit="st") as bar:
            result = outbox.send(client, xapi.batch, on_progress=bar.update)
    except OSError as exc:
        print(f"robopatient records sync: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(files.to_json({"endpoint": xapi.endpoint, **result.to_dict()}))
    else:
        print(f"sent {result.sent}, waiting {result.waiting}, rejected {result.rejected}"
              + (f" ({outbox.rejected})" if result.rejected else ""))
        if result.error:
            print(f"stopped: {result.error}", file=sys.stderr)
    return 1 if result.waiting else 0
