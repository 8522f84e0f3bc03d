"""Progress of long work (benchmarks, cohorts, analyses, syncs) on stderr, with tqdm.

On a terminal: tqdm's bar, redrawn in place. Not on a terminal (a log file, CI, a pipe): the same
status as plain lines, at most one every `PLAIN_EVERY_S` seconds plus the last one, so a log stays
readable. Work done within `DELAY_S` shows nothing (a quick run, or an error at once, prints only
its own lines). `ROBOPATIENT_PROGRESS=0` turns it off; stdout (results, JSON) is never written to.
"""

from __future__ import annotations

import os
import sys
from typing import IO, Any, Iterable, Iterator, TypeVar

from tqdm import tqdm

T = TypeVar("T")
PLAIN_EVERY_S = 10.0
DELAY_S = 2.0


class _Lines:
    """A file for tqdm that turns its carriage-return redraws into whole lines."""

    def __init__(self, out: IO[str]):
        self.out = out

    def write(self, text: str) -> int:
        line = text.replace("\r", "").strip()
        if line:
            self.out.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        self.out.flush()


def _disabled() -> bool:
    return os.environ.get("ROBOPATIENT_PROGRESS", "1") in ("0", "no", "off", "false")


def progress(items: Iterable[T], *, total: int | None = None, desc: str = "", unit: str = "it",
             file: IO[str] | None = None) -> Iterator[T]:
    """`items`, reporting progress as they are consumed."""
    with progress_bar(total=total, desc=desc, unit=unit, file=file) as bar:
        for item in items:
            yield item
            bar.update(1)


def progress_bar(*, total: int | None = None, desc: str = "", unit: str = "it", file: IO[str] | None = None) -> Any:
    """A tqdm bar to `update(n)` by hand (use as a context manager)."""
    out = file if file is not None else sys.stderr
    terminal = hasattr(out, "isatty") and out.isatty()
    if terminal:
        return tqdm(total=total, desc=desc, unit=unit, file=out, disable=_disabled(), dynamic_ncols=True,
                    delay=DELAY_S)
    return tqdm(total=total, desc=desc, unit=unit, file=_Lines(out), disable=_disabled(), ascii=True, ncols=80,
                mininterval=PLAIN_EVERY_S, maxinterval=PLAIN_EVERY_S * 10, delay=DELAY_S)
