"""The real board (or the simulated board, or `robopatient emulate`) on a serial port, via pyserial."""

from __future__ import annotations

import serial
from serial.tools import list_ports

from robopatient.config import SerialConfig
from robopatient.protocol import GetInfo, StreamDecoder, encode
from robopatient.protocol import Info as InfoFrame
from robopatient.sources.framed import FramedSource


class SerialTransport:
    def __init__(self, port: str, baudrate: int, read_timeout_s: float):
        self.port, self.baudrate, self.read_timeout_s = port, baudrate, read_timeout_s
        self._ser: serial.Serial | None = None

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
            ser.timeout = timeout
            # Block for the first byte, then take everything already waiting in one go.
            data = ser.read(1)
            waiting = ser.in_waiting
            return data + ser.read(waiting) if waiting else data
        except (serial.SerialException, OSError, TypeError) as exc:
            # pyserial raises SerialException (or TypeError from a closed fd) when the port vanishes.
            raise OSError(f"{self.port}: {exc}") from exc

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
        super().__init__(SerialTransport(port, config.baudrate, config.read_timeout_s),
                         name=f"serial:{port}", rate_hz=rate_hz,
                         reconnect_initial_s=config.reconnect_initial_s,
                         reconnect_max_s=config.reconnect_max_s)
        self.port = port
