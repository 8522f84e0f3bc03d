"""The simulated board (hardware/sim) running the real firmware image, for end-to-end tests.

`sim_binaries` builds both with make (incremental, so a stale image is rebuilt) or skips with the
missing package named; `sim_board` starts boards on a pty in the test's tmp folder and stops them;
`host` connects the product's SerialSource to them and waits on the board's own clock.
"""

from __future__ import annotations

import json
import queue
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ELF = REPO / "firmware" / "build" / "robopatient.elf"
BOARD = REPO / "hardware" / "sim" / "build" / "board"
ARDUINO_CORE = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino")


def _missing_toolchain() -> str | None:
    for tool, package in (("make", "make"), ("avr-gcc", "gcc-avr"), ("cc", "gcc"), ("pkg-config", "pkg-config")):
        if shutil.which(tool) is None:
            return f"{tool} is missing (package {package})"
    if subprocess.run(["pkg-config", "--exists", "simavr"]).returncode != 0:
        return "libsimavr-dev is missing"
    if not ARDUINO_CORE.is_dir():
        return "arduino-core-avr is missing"
    return None


@pytest.fixture(scope="session")
def sim_binaries() -> tuple[Path, Path]:
    reason = _missing_toolchain()
    if reason:
        pytest.skip(f"missing tool: the simulated board needs the AVR toolchain and simavr: {reason} "
                    "(install scripts/apt-packages.txt)")
    for folder in ("firmware", "hardware/sim"):
        run = subprocess.run(["make", "-s", "-C", str(REPO / folder)], capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, f"make -C {folder} failed:\n{run.stdout}{run.stderr}"
    return ELF, BOARD


def _die_with_parent() -> None:
    # A board left running at --speed max by a killed test run would burn a core for ever.
    import ctypes
    import signal

    PR_SET_PDEATHSIG = 1  # the name in <sys/prctl.h>
    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


class SimBoard:
    """One simulated board process: its pty, its control lines (stdin) and events (stdout)."""

    def __init__(self, folder: Path, binaries: tuple[Path, Path], *args: str, speed: str = "max",
                 name: str = "board", elf: Path | None = None):
        elf, board = (elf or binaries[0]), binaries[1]
        self.port = str(folder / f"{name}.pty")
        self.log_path = folder / f"{name}.log"
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen([str(board), "--pty-link", self.port, "--speed", speed, *args, str(elf)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log,
                                     text=True, bufsize=1, preexec_fn=_die_with_parent)
        self.events: queue.Queue[dict] = queue.Queue()
        self.all_events: list[dict] = []
        threading.Thread(target=self._read_events, daemon=True).start()
        self.ready = self.wait_event("ready", timeout=10)

    def _read_events(self) -> None:
        for line in self.proc.stdout:
            try:
                ev = json.loads(line)
            except ValueError:
                continue
            self.all_events.append(ev)
            self.events.put(ev)

    def wait_event(self, kind: str, timeout: float = 10) -> dict:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no '{kind}' event from the simulated board in {timeout} s; "
                                     f"log: {self.log_path.read_text()[-2000:]}")
            try:
                ev = self.events.get(timeout=left)
            except queue.Empty:
                continue
            if ev.get("event") == kind:
                return ev
            if ev.get("event") == "error" and kind == "ok":
                raise AssertionError(f"board refused a command: {ev}")

    def control(self, line: str) -> dict:
        """Send one control line; returns its 'ok' event (with the simulated time)."""
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.wait_event("stats" if line == "stats" else "ok")

    def stats(self) -> dict:
        return self.control("stats")

    def stop(self) -> dict | None:
        """Stop gracefully (the EEPROM file is written); returns the exit statistics."""
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
            except (BrokenPipeError, ValueError):
                pass
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        exits = [e for e in self.all_events if e.get("event") == "exit"]
        return exits[-1] if exits else None


@pytest.fixture
def sim_board(sim_binaries, tmp_path):
    """Factory: sim_board(*board_args, speed="max", elf=None) -> SimBoard; all stopped at the end.
    `elf` runs another AVR program than the firmware (the HX711 model's probe)."""
    boards: list[SimBoard] = []

    def start(*args: str, speed: str = "max", name: str | None = None, elf: Path | None = None) -> SimBoard:
        b = SimBoard(tmp_path, sim_binaries, *args, speed=speed, name=name or f"board{len(boards)}", elf=elf)
        boards.append(b)
        return b

    yield start
    for b in boards:
        b.stop()


# --------------------------------------------------------------------------- host side

NOMINAL_RATE_HZ = 80.0


class Host:
    """The product's own SerialSource on a simulated board's pty, plus ways to wait on board time."""

    nominal_rate_hz = NOMINAL_RATE_HZ

    def __init__(self) -> None:
        self.sources: list = []

    def connect(self, port: str):
        from robopatient.config import SerialConfig
        from robopatient.sources.serial_source import SerialSource

        src = SerialSource(SerialConfig(port=port), port=port)
        self.sources.append(src)
        src.start(wait_info_s=5.0)
        assert src.status().info is not None, f"no INFO from the board: {src.status()}"
        return src

    @staticmethod
    def collect(src, until_device_s: float, wall_timeout_s: float = 60.0):
        """Samples until the host's device timeline (board seconds since the first boot, continued
        across reboots) passes `until_device_s`."""
        from robopatient.blocks import RawBlock

        blocks = []
        deadline = time.monotonic() + wall_timeout_s
        while time.monotonic() < deadline:
            block = src.read(timeout=0.1)
            if block is not None:
                blocks.append(block)
                if block.t_device_s[-1] >= until_device_s:
                    return RawBlock.concat(blocks)
        got = blocks[-1].t_device_s[-1] if blocks else None
        raise AssertionError(f"board time did not reach {until_device_s} s in {wall_timeout_s} s (at {got})")

    @staticmethod
    def device_now(src) -> float:
        """The board's clock, from its next samples."""
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            block = src.read(timeout=0.1)
            if block is not None:
                return float(block.t_device_s[-1])
        raise AssertionError("no samples from the board")

    def close(self) -> None:
        for src in self.sources:
            src.close()


@pytest.fixture
def host():
    h = Host()
    yield h
    h.close()
