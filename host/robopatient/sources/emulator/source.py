"""The board emulator in process: the same BoardModel as `robopatient emulate`, no pty.

There is no reader thread: the consumer's `read()` does the I/O (see framed.py). On the real
clock it waits (up to its timeout) for the model's next frame; on a virtual clock the session
engine advances time and `read()` collects what the board sent meanwhile.
"""

from __future__ import annotations

from robopatient.clock import Clock, RealClock
from robopatient.config import EmulatorConfig
from robopatient.sources.emulator.board_model import BoardModel
from robopatient.sources.emulator.profiles import Profile
from robopatient.sources.framed import FramedSource


class EmulatorTransport:
    def __init__(self, model: BoardModel, clock: Clock):
        self.model, self.clock = model, clock
        self._t0 = clock.now()
        self._unplugged_until = -1.0
        self._open = False

    def t(self) -> float:
        return self.clock.now() - self._t0

    def unplug(self, duration_s: float) -> None:
        """Simulate pulling the USB cable for `duration_s`; the board reboots when plugged back."""
        self._unplugged_until = self.t() + duration_s

    def open(self) -> None:
        if self.t() < self._unplugged_until:
            raise OSError("emulated board unplugged")
        if not self._open:
            self.model.boot(self.t())
        self._open = True

    def read(self, timeout: float) -> bytes:
        if self.t() < self._unplugged_until:
            self._open = False
            raise OSError("emulated board unplugged")
        if not self.clock.virtual:
            wait = self.model.next_event_s() - self.t()
            self.clock.sleep(min(max(wait, 0.0), timeout))
        return self.model.advance(self.t())

    def write(self, data: bytes) -> None:
        if self._open:
            self.model.receive(data, self.t())

    def close(self) -> None:
        self._open = False


class EmulatorSource(FramedSource):
    def __init__(self, config: EmulatorConfig | None = None, profile: Profile | None = None,
                 clock: Clock | None = None):
        config = config or EmulatorConfig()
        clock = clock or RealClock()
        self.model = BoardModel(config, profile)
        self.emulator = EmulatorTransport(self.model, clock)
        super().__init__(self.emulator, name="emulator", rate_hz=config.rate_hz, clock=clock)

    @property
    def profile(self) -> Profile:
        return self.model.profile

    @profile.setter
    def profile(self, profile: Profile) -> None:
        self.model.profile = profile
