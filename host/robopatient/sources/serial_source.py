"""The real board (or the simulated board, or `robopatient emulate`) on a serial port, via pyserial."""

from __future__ import annotations

import os
import select
import time

import serial
from serial.tools import list_ports

from robopatient.config import SerialConfig
from robopatient.protocol import GetInfo, StreamDecoder, encode
from robopatient.protocol import Info as InfoFrame
from robopatient.sources.framed import FramedSource


class SerialTransport:
    def __init__(self, port: str, baudrate: int, read_timeout_s: float, min_read_interval_s: float = 0.0):
        self.port, self.baudrate, self.read_timeout_s = port, baudrate, read_timeout_s
        self.min_read_interval_s = min_read_interval_s
        self._ser: serial.Serial | None = None
        self._last_read = 0.0

    def open(self) -> None:
        try:
            self._ser = serial.Serial(self.port, self.baudrate, timeout=self.read_timeout_s,
                                      write_timeout=0.5, exclusive=True)
        except (serial.SerialException, ValueError) as exc:
            raise OSError(str(exc)) from exc

    def read(self, timeout: float) -> bytes:
        ser = self._ser
        if ser is None:
            raise OSError("port not open")
        try:
            data = self._read_posix(ser, timeout) if os.name == "posix" else self._read_pyserial(ser, timeout)
        except (serial.SerialException, OSError, TypeError, ValueError) as exc:
            # The port vanished (unplugged, pty closed): pyserial raises SerialException, a
            # closed fd gives OSError/TypeError/ValueError.
            raise OSError(f"{self.port}: {exc}") from exc
        if data and self.min_read_interval_s > 0:
            # A read sooner than min_read_interval after the previous one waits out the rest, so
            # a fast stream is read in batches (CPU) while a lone frame is read at once.
            wait = self._last_read + self.min_read_interval_s - time.monotonic()
            if wait > 0:
                time.sleep(wait)
                data += self._read_posix(ser, 0) if os.name == "posix" else self._read_pyserial(ser, 0)
            self._last_read = time.monotonic()
        return data

    @staticmethod
    def _read_posix(ser: serial.Serial, timeout: float) -> bytes:
        # select + os.read on the port's fd: one wake-up per batch. pyserial's read() loops with
        # a Timeout object per call, which costs several times more CPU per frame at 1 kHz.
        fd = ser.fileno()
        if not select.select([fd], [], [], timeout)[0]:
            return b""
        data = os.read(fd, 65536)
        if not data:  # readable but empty: the other end is gone (pty master closed)
            raise OSError("device disconnected")
        return data

    @staticmethod
    def _read_pyserial(ser: serial.Serial, timeout: float) -> bytes:
        if ser.timeout != timeout:  # each change is a port reconfiguration: only when needed
            ser.timeout = timeout
        data = ser.read(1)
        waiting = ser.in_waiting
        return data + ser.read(waiting) if waiting else data

    def write(self, data: bytes) -> None:
        if self._ser is None:
            raise OSError("port not open")
        try:
            self._ser.write(data)
        except (serial.SerialException, OSError) as exc:
            raise OSError(f"{self.port}: {exc}") from exc

    def close(self) -> None:
        if self._ser is not None:
            try:
                self._ser.close()
            finally:
                self._ser = None


def probe_port(port: str, baudrate: int, timeout: float = 0.5) -> bool:
    """True if a Robopatient board answers GET_INFO on `port`."""
    try:
        with serial.Serial(port, baudrate, timeout=timeout) as ser:
            ser.write(encode(GetInfo(seq=1)))
            dec = StreamDecoder()
            for _ in range(8):
                if any(isinstance(f, InfoFrame) for f in dec.feed(ser.read(256))):
                    return True
    except (serial.SerialException, OSError, ValueError):
        pass
    return False


def find_board(config: SerialConfig) -> str:
    """The board's port: by USB id first, else the first port that answers GET_INFO."""
    ports = list(list_ports.comports())
    known = {tuple(ids) for ids in config.usb_ids}
    by_id = [p.device for p in ports if (p.vid, p.pid) in known]
    for device in by_id + [p.device for p in ports if p.device not in by_id]:
        if probe_port(device, config.baudrate):
            return device
    listing = ", ".join(f"{p.device} ({p.description})" for p in ports) or "none"
    raise OSError(f"no Robopatient board found; serial ports seen: {listing}. "
                  "Plug the board in, or give --port.")


class SerialSource(FramedSource):
    """A board on `port` (found automatically when empty); reconnects by itself when it vanishes."""

    def __init__(self, config: SerialConfig | None = None, port: str | None = None, rate_hz: float = 0.0):
        config = config or SerialConfig()
        port = port or config.port or find_board(config)
        super().__init__(SerialTransport(port, config.baudrate, config.read_timeout_s,
                                         config.min_read_interval_s),
                         name=f"serial:{port}", rate_hz=rate_hz,
                         reconnect_initial_s=config.reconnect_initial_s,
                         reconnect_max_s=config.reconnect_max_s)
        self.port = port
