"""A private JACK server on the dummy driver and a loopback recorder (tests and the benchmark).

With no sound card, `jackd -d dummy` still runs a real audio graph: PortAudio's JACK host API
opens a real stream on it, and a second JACK client (`LoopbackRecorder`, via the JACK-Client
package) connected to the stream's output port records exactly what was played, cycle by cycle,
with the host monotonic time of each cycle's start.

PortAudio connects to the server named by JACK_DEFAULT_SERVER when it initialises, so call
`use_server(name)` before opening a player (it re-initialises PortAudio if already loaded).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
import types
import uuid
from pathlib import Path

import numpy as np


class JackUnavailable(RuntimeError):
    """jackd (or libjack) is not installed, or the server did not come up."""


class JackServer:
    """`jackd --no-realtime -d dummy -r RATE -p PERIOD` under a unique server name."""

    def __init__(self, rate: int = 48_000, period: int = 256, name: str | None = None,
                 sync: bool = False) -> None:
        self.rate, self.period, self.sync = rate, period, sync
        self.name = name or f"robopatient-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self.proc: subprocess.Popen[bytes] | None = None
        self.log_path = Path(tempfile.gettempdir()) / f"{self.name}.log"

    def command(self) -> list[str]:
        exe = shutil.which("jackd")
        if exe is None:
            raise JackUnavailable("jackd is not installed (Debian package jackd2)")
        return [exe, "-n", self.name, "--no-realtime", *(["-S"] if self.sync else []),
                "-d", "dummy", "-r", str(self.rate), "-p", str(self.period)]

    def start(self, timeout: float = 15.0) -> "JackServer":
        cmd = self.command()
        if self.ready():  # it would answer for us and our jackd would exit unseen
            raise JackUnavailable(f"a JACK server named {self.name!r} is already running")
        env = dict(os.environ, JACK_NO_AUDIO_RESERVATION="1", JACK_DEFAULT_SERVER=self.name)
        with open(self.log_path, "wb") as log:
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                         stdin=subprocess.DEVNULL, start_new_session=True,
                                         preexec_fn=_die_with_parent)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise JackUnavailable(f"jackd exited with {self.proc.returncode}: {self.log_tail()}")
            if self.ready() and self.proc.poll() is None:
                return self
            time.sleep(0.1)
        self.stop()
        raise JackUnavailable(f"jackd did not come up within {timeout} s: {self.log_tail()}")

    def ready(self) -> bool:
        jack = _import_jack()
        jack.set_error_function(lambda message: None)  # "cannot connect" is expected while starting
        try:
            client = jack.Client("robopatient-probe", no_start_server=True, servername=self.name)
        except jack.JackError:
            return False
        finally:
            jack.set_error_function(None)
        client.close()
        return True

    def log_tail(self, chars: int = 600) -> str:
        try:
            return self.log_path.read_text(errors="replace")[-chars:].strip()
        except OSError:
            return "(no log)"

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
            self.log_path.unlink(missing_ok=True)
        self.proc = None

    def __enter__(self) -> "JackServer":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _die_with_parent() -> None:
    """In the child: ask Linux to SIGTERM jackd when its parent dies (a killed test run must
    not leave a server behind)."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _import_jack() -> types.ModuleType:
    try:
        import jack  # JACK-Client; loads libjack at import
    except (ImportError, OSError) as exc:
        raise JackUnavailable(f"the JACK client library is not available: {exc}") from exc
    return jack


def use_server(name: str) -> None:
    """Point PortAudio at JACK server `name` (re-scans devices if sounddevice is loaded)."""
    os.environ["JACK_DEFAULT_SERVER"] = name
    os.environ.setdefault("JACK_NO_START_SERVER", "1")
    sd = sys.modules.get("sounddevice")
    if sd is not None:
        # Documented way to make PortAudio re-enumerate devices; no stream may be open.
        sd._terminate()
        sd._initialize()


def release_portaudio() -> None:
    """Close PortAudio's JACK client before the server stops (else PortAudio aborts at exit).
    Call `use_server` or `sounddevice._initialize()` before using sounddevice again."""
    sd = sys.modules.get("sounddevice")
    if sd is not None and sd._initialized > 0:
        sd._terminate()


class LoopbackRecorder:
    """A JACK client recording one output port of the graph into a preallocated buffer."""

    def __init__(self, server: str, seconds: float = 60.0, name: str = "robopatient-loopback") -> None:
        jack = _import_jack()
        self._jack = jack
        self.client = jack.Client(name, no_start_server=True, servername=server)
        self.samplerate = int(self.client.samplerate)
        self.blocksize = int(self.client.blocksize)
        self.port = self.client.inports.register("in")
        self.buffer = np.zeros(int(seconds * self.samplerate), np.float32)
        self.cycle_start = np.zeros(len(self.buffer) // self.blocksize + 1)
        self.frames = 0
        self.recording = False
        self.client.set_process_callback(self._process)
        self.client.activate()

    def _process(self, frames: int) -> None:
        if not self.recording or self.frames + frames > len(self.buffer):
            return
        # Cycle start on the monotonic clock: now minus the time JACK says has passed in the cycle.
        self.cycle_start[self.frames // self.blocksize] = (
            time.monotonic() - self.client.frames_since_cycle_start / self.samplerate)
        self.buffer[self.frames:self.frames + frames] = self.port.get_array()
        self.frames += frames

    def connect(self, client_prefix: str = "PortAudio", channel: int = 0) -> str:
        """Connect channel `channel` of the open PortAudio stream (a client named
        `client_prefix*`; PortAudio numbers ports on across streams: out_0, out_1, then out_2...)."""
        ports = [p.name for p in self.client.get_ports(is_audio=True, is_output=True)]
        mine = sorted((p for p in ports if p.startswith(client_prefix) and ":out_" in p),
                      key=lambda p: int(p.rsplit("_", 1)[1]))
        if len(mine) <= channel:
            raise JackUnavailable(f"no JACK output port {client_prefix}*:out_<n> for channel "
                                  f"{channel}; ports: {ports}")
        for p in self.port.connections:  # a previous stream's port, if still there
            self.client.disconnect(p, self.port)
        self.client.connect(mine[channel], self.port)
        return mine[channel]

    def start(self) -> None:
        self.frames = 0
        self.recording = True

    def stop(self) -> np.ndarray:
        self.recording = False
        return self.buffer[:self.frames].copy()

    def time_of(self, frame: int) -> float:
        """Monotonic time of recorded frame `frame` (at the JACK graph, not yet at a DAC)."""
        block, offset = divmod(frame, self.blocksize)
        return float(self.cycle_start[block] + offset / self.samplerate)

    def freewheel(self, on: bool) -> None:
        """JACK freewheel: run the graph as fast as the clients allow (no real-time pacing)."""
        self.client.set_freewheel(on)

    def close(self) -> None:
        self.recording = False
        self.client.deactivate()
        self.client.close()


def first_sound(recording: np.ndarray, start: int = 0) -> int | None:
    """Index of the first non-zero sample at or after `start` (the mixer's silence is exact 0)."""
    nz = np.flatnonzero(recording[start:])
    return int(start + nz[0]) if len(nz) else None


def leading_zeros(x: np.ndarray) -> int:
    nz = np.flatnonzero(x)
    return int(nz[0]) if len(nz) else len(x)
