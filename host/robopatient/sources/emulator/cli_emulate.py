"""`robopatient emulate`: the board emulator on a pseudo-terminal, in real time.

Prints `PTY <path>` as its first line; a host connects to that path (or to `--link`, a symlink
that survives reconnects) exactly as to a real board. Faults and live force are controlled by
lines on stdin, each answered with `OK ...` on stdout:

    force N | press [X Y] | release   live force (with --profile live; X Y: plate mm)
    drop N | corrupt N             lose / corrupt the next N sample frames
    stall S                        send nothing for S seconds
    disconnect S                   close the pty, reopen a new one after S seconds (`PTY <path>` again)
    dead CH | alive CH | saturate CH   channel faults (CH 1..4)
    quit
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import select
import sys
import time
import tty
from pathlib import Path

from robopatient.config import load_config
from robopatient.errors import RobopatientError
from robopatient.sources.emulator.board_model import BoardModel
from robopatient.sources.emulator.profiles import LiveProfile, parse_profile


class PtyBoard:
    def __init__(self, model: BoardModel, link: str | None = None):
        self.model = model
        self.link = Path(link) if link else None
        self.master = self.slave = -1
        self.path = ""
        self._t0 = time.monotonic()
        self._reopen_at: float | None = None
        self.bytes_dropped = 0

    def t(self) -> float:
        return time.monotonic() - self._t0

    def open(self) -> str:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no line discipline: 0x00 and 0x0A must pass untouched
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".new")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(self.path)
            os.replace(tmp, self.link)
        return self.path

    def close(self) -> None:
        for fd in (self.master, self.slave):
            if fd >= 0:
                os.close(fd)
        self.master = self.slave = -1

    def remove_link(self) -> None:
        """At exit: a --link left behind would point at a pty that no longer exists (or at another
        program's); removed only while it is still ours."""
        if self.link is not None and self.link.is_symlink() and os.readlink(self.link) == self.path:
            self.link.unlink()

    def disconnect(self, seconds: float) -> None:
        self.close()
        self._reopen_at = time.monotonic() + seconds

    def step(self, timeout: float) -> str | None:
        """Run the board for up to `timeout` s; return the new pty path after a reopen."""
        if self.master < 0:
            if self._reopen_at is not None and time.monotonic() >= self._reopen_at:
                self._reopen_at = None
                return self.open()
            time.sleep(min(timeout, 0.01))
            self.model.advance(self.t())  # the board runs on while unplugged; its bytes are lost
            return None
        wait = max(0.0, min(timeout, self.model.next_event_s() - self.t()))
        readable, _, _ = select.select([self.master], [], [], wait)
        if readable:
            try:
                data = os.read(self.master, 4096)
            except OSError:
                data = b""
            if data:
                self.model.receive(data, self.t())
        out = self.model.advance(self.t())
        if out:
            try:
                os.write(self.master, out)
            except BlockingIOError:  # nobody reading and the pty buffer is full: the bytes are lost
                self.bytes_dropped += len(out)
            except OSError:
                self.bytes_dropped += len(out)
        return None


def _arg(args: list[str], i: int, lo: float, hi: float, integer: bool = False) -> float:
    """Argument i as a finite number in [lo, hi]; RobopatientError says why not."""
    if i >= len(args):
        raise RobopatientError(f"argument {i + 1} is missing")
    try:
        value = int(args[i]) if integer else float(args[i])
    except ValueError:
        raise RobopatientError(f"{args[i]!r} is not {'a whole number' if integer else 'a number'}") from None
    if not (lo <= value <= hi):  # also false for nan
        raise RobopatientError(f"{args[i]} is outside {lo:g}..{hi:g}")
    return value


def handle_command(line: str, board: PtyBoard) -> str:
    words = line.split()
    if not words:
        return ""
    cmd, args = words[0], words[1:]
    model, faults = board.model, board.model.faults
    try:
        if cmd == "drop":
            faults.drop_next += int(_arg(args, 0, 0, 1e6, True))
        elif cmd == "corrupt":
            faults.corrupt_next += int(_arg(args, 0, 0, 1e6, True))
        elif cmd == "stall":
            faults.stall_until_s = board.t() + _arg(args, 0, 0, 3600)
        elif cmd == "disconnect":
            board.disconnect(_arg(args, 0, 0, 3600))
        elif cmd in ("dead", "alive"):
            model.dead_channel(int(_arg(args, 0, 1, 4, True)) - 1, cmd == "dead")
        elif cmd == "saturate":
            faults.saturate_channels.add(int(_arg(args, 0, 1, 4, True)) - 1)
        elif cmd in ("force", "press", "release"):
            if not isinstance(model.profile, LiveProfile):
                return "ERR force control needs --profile live"
            if cmd == "force":
                model.profile.set_force(_arg(args, 0, -50, 500))
            elif cmd == "press" and args:  # press X_MM Y_MM: at that place on the plate
                model.profile.set_pressed(True, _arg(args, 0, -1000, 1000), _arg(args, 1, -1000, 1000))
            else:
                model.profile.set_pressed(cmd == "press")
        elif cmd == "quit":
            return "BYE"
        else:
            return f"ERR unknown command {cmd!r}"
    except RobopatientError as exc:
        return f"ERR bad arguments for {cmd!r}: {exc}"
    return "OK " + " ".join(words)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="TOML configuration file")
    p.add_argument("--rate", type=float, help="sample rate in Hz (10..1000; default from config: 80)")
    p.add_argument("--profile", default="rest", help="rest | press[:PEAK_N[:PERIOD_S]][@X,Y] | trace:FILE | live")
    p.add_argument("--link", help="also make a symlink at this path to the current pty (removed at exit)")
    p.add_argument("--noise", type=float, help="per-cell noise in N (1 sigma)")
    p.add_argument("--seed", type=int, help="seed of the noise (default: acquisition.emulator.seed)")
    p.add_argument("--duration", type=float, default=0.0, help="exit after S seconds (0: run until quit)")


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config).acquisition.emulator  # a ConfigError: one line, exit 2 (cli.main)
    if args.rate is not None:
        if not 10 <= args.rate <= 1000:
            print("robopatient emulate: --rate must be between 10 and 1000 Hz", file=sys.stderr)
            return 2
        config = dataclasses.replace(config, rate_hz=args.rate)
    if args.noise is not None:
        config = dataclasses.replace(config, noise_n=args.noise)
    if args.seed is not None:
        config = dataclasses.replace(config, seed=args.seed)
    profile = parse_profile(args.profile)  # RobopatientError (a trace file's too): one line, exit 2
    board = PtyBoard(BoardModel(config, profile), args.link)
    stdin_fd: int | None = sys.stdin.fileno() if sys.stdin is not None else None
    stdin_buf = ""
    end = time.monotonic() + args.duration if args.duration > 0 else None
    try:  # from the first PTY line on, a stop (Ctrl+C, SIGTERM) goes through the finally below
        print(f"PTY {board.open()}", flush=True)
        while end is None or time.monotonic() < end:
            new_path = board.step(0.005)
            if new_path:
                print(f"PTY {new_path}", flush=True)
            if stdin_fd is not None and select.select([stdin_fd], [], [], 0)[0]:
                chunk = os.read(stdin_fd, 4096).decode(errors="replace")
                if not chunk:
                    stdin_fd = None  # stdin closed: keep running until --duration or a signal
                stdin_buf += chunk
                while "\n" in stdin_buf:
                    line, stdin_buf = stdin_buf.split("\n", 1)
                    reply = handle_command(line, board)
                    if reply:
                        print(reply, flush=True)
                    if reply == "BYE":
                        return 0
    finally:
        board.close()
        board.remove_link()
    return 0
