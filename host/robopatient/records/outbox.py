"""The durable xAPI outbox of a data folder, and the sender that empties it into the LRS.

Nothing is lost when the network is not there: an exam's statements are written to the outbox on
disk first (`<data_dir>/.xapi-outbox/pending/<statement id>.json`, each file written whole and
fsync'd before it is renamed into place) and only then sent. A statement the LRS has accepted
moves to `sent/`; one it refuses for good (HTTP 400/404/409/413...) moves to `rejected/` with the
reason beside it, so one bad statement never blocks the rest. `enqueued.txt` lists the exam
folders whose statements are in the outbox, so `collect()` adds each ended exam once, including
exams that ended while the kiosk could not write the outbox (a crash between debrief and outbox).

Sending is in batches, oldest first; a failure that may pass (no network, timeout, HTTP 5xx, 401)
leaves the statements pending. Statement ids are stable, so a batch sent twice (the answer was
lost) is stored once. `BackgroundSender` retries with exponential back-off and jitter between
`retry_min_s` and `retry_max_s`; it exists only when `[records.xapi]` has an endpoint.
"""

from __future__ import annotations

import os
import random
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from robopatient import files
from robopatient.config import XapiConfig
from robopatient.errors import InputError, RobopatientError
from robopatient.records.durable import append_durable, write_atomic
from robopatient.records.errors import gated
from robopatient.records.xapi import LrsClient, XapiError, exam_statements

OUTBOX = ".xapi-outbox"
ENQUEUED = "enqueued.txt"


def _move(path: Path, folder: Path) -> None:
    """Into sent/ or rejected/; gone already means another sender moved it (the LRS keeps it once)."""
    try:
        os.replace(path, folder / path.name)
    except FileNotFoundError:
        pass


@dataclass(frozen=True)
class SyncResult:
    sent: int  # accepted by the LRS in this run
    waiting: int  # still pending
    rejected: int  # refused for good in this run (kept in rejected/)
    error: str = ""  # why sending stopped early (the LRS unreachable...), "" if it did not

    def to_dict(self) -> dict[str, Any]:
        return self.__dict__.copy()


class Outbox:
    def __init__(self, data_dir: str | Path):
        self.data_dir = Path(data_dir)
        self.root = self.data_dir / OUTBOX
        self.pending, self.sent, self.rejected = (self.root / n for n in ("pending", "sent", "rejected"))
        self._lock = threading.Lock()

    def _ensure(self) -> None:
        for d in (self.pending, self.sent, self.rejected):
            d.mkdir(parents=True, exist_ok=True)

    def enqueued(self) -> set[str]:
        try:
            return set(files.read_text(self.root / ENQUEUED, "events", no_follow=True).split("\n")) - {""}
        except InputError as exc:
            if files.missing(exc):
                return set()
            raise gated(exc) from exc

    def add(self, folder: str | Path, config: XapiConfig) -> int:
        """Put one ended exam's statements in the outbox (once); returns how many were added."""
        folder = Path(folder)
        with self._lock:
            if folder.name in self.enqueued():
                return 0
            statements = exam_statements(folder, config)
            if not statements and not (folder / "debrief.json").exists() \
                    and not (folder / "interrupted.json").exists():
                return 0  # still running: added when it ends
            self._ensure()
            added = 0
            for st in statements:
                name = st["id"] + ".json"
                if not any((d / name).exists() for d in (self.pending, self.sent, self.rejected)):
                    write_atomic(self.pending / name, files.to_json(st, sort_keys=True).encode("utf-8"))
                    added += 1
            append_durable(self.root / ENQUEUED, (folder.name + "\n").encode("utf-8"))
            return added

    def collect(self, config: XapiConfig) -> int:
        """Add every ended exam of the data folder not yet in the outbox."""
        done = self.enqueued()
        added = 0
        try:
            entries = sorted(os.scandir(self.data_dir), key=lambda e: e.name)
        except OSError:
            return 0
        for entry in entries:
            if entry.name in done or entry.name.startswith(".") or not entry.is_dir(follow_symlinks=False):
                continue
            if not os.path.isfile(os.path.join(entry.path, "exam.json")):
                continue
            try:
                added += self.add(entry.path, config)
            except (OSError, RobopatientError):
                continue  # an unreadable exam folder: the trainee index shows why; nothing to send
        return added

    def waiting(self) -> list[Path]:
        """Pending statements, oldest first."""
        try:
            pending = [p for p in self.pending.iterdir() if p.suffix == ".json"]
        except FileNotFoundError:
            return []
        return sorted(pending, key=lambda p: (p.stat().st_mtime_ns, p.name))

    def send(self, client: LrsClient, batch: int = 50, on_progress: Callable[[int], None] | None = None) -> SyncResult:
        """Send the pending statements; stop at the first failure that may pass later."""
        sent = rejected = 0
        error = ""
        waiting = self.waiting()
        for i in range(0, len(waiting), batch):
            chunk, statements = [], []
            for p in waiting[i:i + batch]:
                try:
                    statements.append(files.read_json(p, "statement", no_follow=True))
                    chunk.append(p)
                except InputError as exc:
                    if files.missing(exc):  # another sender (records sync beside the kiosk) took it
                        continue
                    self._reject(p, f"unreadable outbox file: {exc}")  # damaged: kept aside, never sent
                    rejected += 1
            try:
                if statements:
                    client.post(statements)
            except XapiError as exc:
                if exc.retry:
                    error = str(exc)
                    break
                # The LRS refuses the batch: send it one by one, so only the bad ones are set aside.
                n_sent, n_rejected, error = self._send_each(client, chunk)
                sent, rejected = sent + n_sent, rejected + n_rejected
                if error:
                    break
            else:
                for p in chunk:
                    _move(p, self.sent)
                sent += len(chunk)
            if on_progress is not None:
                on_progress(len(waiting[i:i + batch]))
        return SyncResult(sent, len(self.waiting()), rejected, error)

    def _send_each(self, client: LrsClient, paths: list[Path]) -> tuple[int, int, str]:
        sent = rejected = 0
        for p in paths:
            try:
                client.post([files.read_json(p, "statement", no_follow=True)])
            except XapiError as exc:
                if exc.retry:
                    return sent, rejected, str(exc)
                self._reject(p, str(exc))
                rejected += 1
            else:
                _move(p, self.sent)
                sent += 1
        return sent, rejected, ""

    def _reject(self, path: Path, reason: str) -> None:
        self._ensure()
        _move(path, self.rejected)
        write_atomic(self.rejected / (path.stem + ".reason.txt"), (reason + "\n").encode("utf-8"))


class BackgroundSender:
    """One daemon thread: collects ended exams into the outbox and sends them; after a failure it
    waits retry_min_s, doubling up to retry_max_s (with jitter), or until `notify()` (an exam
    ended). `stop()` ends it; what was not sent stays in the outbox for the next start or
    `robopatient records sync`."""

    def __init__(self, data_dir: str | Path, config: XapiConfig, client: LrsClient | None = None):
        self.outbox = Outbox(data_dir)
        self.config = config
        self.client = client or LrsClient.from_config(config)
        self.last: SyncResult | None = None
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="xapi-sender", daemon=True)

    def start(self) -> "BackgroundSender":
        self._thread.start()
        return self

    def notify(self) -> None:
        self._wake.set()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout)

    def _run(self) -> None:
        delay = self.config.retry_min_s
        while not self._stop.is_set():
            self._wake.clear()
            try:
                self.outbox.collect(self.config)
                self.last = self.outbox.send(self.client, self.config.batch)
            except OSError as exc:  # the data folder itself is unwritable: try again later
                self.last = SyncResult(0, len(self.outbox.waiting()), 0, f"outbox: {exc}")
            if self.last.error or self.last.waiting:
                wait = delay * random.uniform(0.8, 1.2)
                delay = min(delay * 2, self.config.retry_max_s)
            else:
                wait = self.config.retry_max_s
                delay = self.config.retry_min_s
            self._wake.wait(wait)
