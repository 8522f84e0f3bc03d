"""A real learning record store for the tests: ralph (ralph-malph[lrs,cli]) with its file-system
backend and HTTP basic auth, on 127.0.0.1 only, started and stopped by the test.

ralph pins web-stack versions (fastapi, uvicorn, click) older than the ones the dev tools need, so
`scripts/setup` installs it into its own virtualenv, `.venv-lrs` (ROBOPATIENT_RALPH_VENV overrides).

ralph 5.1's file-system LRS backend writes its statements file with the data backend's default
operation, CREATE, so every POST after the first fails with HTTP 500 ("already exists"). The
launcher below sets that backend's default to APPEND (ralph's own operation for adding records)
before uvicorn imports the app; everything else is ralph as shipped.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
USER, PASSWORD = "kiosk", "lrs-test-secret-7d1f"
HOME_PAGE = "https://robopatient.example/trainees"


LAUNCHER = """
import sys
import uvicorn
from ralph.backends.data.base import BaseOperationType
from ralph.backends.lrs.fs import FSLRSBackend
FSLRSBackend.default_operation_type = BaseOperationType.APPEND
uvicorn.run("ralph.api:app", host="127.0.0.1", port=int(sys.argv[1]), log_level="warning")
"""


def ralph_venv() -> Path:
    return Path(os.environ.get("ROBOPATIENT_RALPH_VENV", REPO / ".venv-lrs"))


def available() -> bool:
    return (ralph_venv() / "bin" / "ralph").is_file()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Lrs:
    def __init__(self, root: Path):
        self.root = root
        self.store = root / "store"
        self.store.mkdir(parents=True, exist_ok=True)
        self.port = _free_port()
        self.endpoint = f"http://127.0.0.1:{self.port}/xAPI/"
        self.proc: subprocess.Popen | None = None
        self.env = {**os.environ, "RALPH_APP_DIR": str(root / "app"), "RALPH_AUTH_FILE": str(root / "auth.json"),
                    "RALPH_RUNSERVER_BACKEND": "fs", "RALPH_BACKENDS__LRS__FS__DEFAULT_DIRECTORY_PATH": str(self.store),
                    "RALPH_SENTRY_DSN": ""}
        subprocess.run([str(ralph_venv() / "bin" / "ralph"), "auth", "-u", USER, "-p", PASSWORD, "-s", "all",
                        "-A", USER, HOME_PAGE, "-w"], env=self.env, check=True, capture_output=True, timeout=120)

    def start(self, timeout: float = 60.0) -> None:
        self.proc = subprocess.Popen(
            [str(ralph_venv() / "bin" / "python"), "-c", LAUNCHER, str(self.port)],
            env=self.env, stdout=open(self.root / "lrs.log", "ab"), stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the LRS exited: {(self.root / 'lrs.log').read_text()[-2000:]}")
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/__heartbeat__", timeout=1.0):
                    return
            except OSError:
                time.sleep(0.2)
        raise RuntimeError("the LRS did not answer within the time allowed")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self.proc = None

    def stored_lines(self) -> list[str]:
        """Every statement line the file-system backend wrote (duplicates would show here)."""
        return [line for p in sorted(self.store.glob("*.jsonl")) for line in p.read_text().splitlines() if line]
