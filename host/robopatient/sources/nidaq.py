"""The original lab set-up: a National Instruments DAQ (USB-6212), four AI channels, via nidaqmx.

Continuous acquisition at 1 kHz on Dev1/ai1..ai4 (+-0.2 V) read in blocks by a thread with
nidaqmx's AnalogMultiChannelReader; volts become newtons with the measured per-cell N/V scales.
The device clock is the sample index / rate (the DAQ's own sample clock).
"""

from __future__ import annotations

import threading
import time

import numpy as np

from robopatient.blocks import LinkEvent, LinkState, RawBlock, Units
from robopatient.config import NidaqConfig
from robopatient.sources.base import RateMeter, Source, SourceUnavailable

RETRY_S = 5.0  # between attempts to open a missing driver or device


class NidaqError(SourceUnavailable):
    """The NI-DAQmx driver or the device is missing or failed; the message says what to do."""


class NidaqSource(Source):
    units = Units.VOLTS

    def __init__(self, config: NidaqConfig | None = None):
        self.config = config or NidaqConfig()
        self.name = f"nidaq:{self.config.device}"
        super().__init__()
        self._status.configured_rate_hz = self.config.rate_hz
        self._task = None
        self._thread: threading.Thread | None = None
        self._running = False
        self._rate = RateMeter()

    def start(self) -> None:
        """Open the task, or (driver or device absent) say why in the status and keep trying every
        RETRY_S seconds, as the serial source does for an unplugged board: the kiosk shows the cause
        and comes up by itself once the device is there; one-shot commands refuse via ensure_open."""
        self._running = True
        try:
            self.open_task()
        except NidaqError as exc:
            self._event(LinkEvent(time.monotonic(), LinkState.DISCONNECTED,
                                  f"{self.name}: {exc}; retrying every {RETRY_S:g} s"))
        self._thread = threading.Thread(target=self._run, name="nidaq-reader", daemon=True)
        self._thread.start()

    def open_task(self) -> None:
        """Open and start the task; raise NidaqError with a remedy if the driver or the device is absent."""
        try:
            import nidaqmx
            from nidaqmx.constants import AcquisitionType, TerminalConfiguration
            from nidaqmx.stream_readers import AnalogMultiChannelReader
        except ImportError as exc:
            raise NidaqError(f"the nidaqmx package is not installed ({exc}); pip install nidaqmx") from exc
        c = self.config
        try:
            task = nidaqmx.Task()
        except nidaqmx.errors.DaqNotFoundError as exc:
            raise NidaqError("the NI-DAQmx driver is not installed: install NI-DAQmx from ni.com "
                             "(or `python -m nidaqmx installdriver`), or use --source serial/emulator") from exc
        try:
            for ch in c.channels:
                task.ai_channels.add_ai_voltage_chan(f"{c.device}/{ch}", min_val=-c.range_v, max_val=c.range_v,
                                                     terminal_config=TerminalConfiguration.DIFF)
            task.timing.cfg_samp_clk_timing(c.rate_hz, sample_mode=AcquisitionType.CONTINUOUS,
                                            samps_per_chan=int(c.rate_hz * 10))
            reader = AnalogMultiChannelReader(task.in_stream)
            task.start()
        except nidaqmx.errors.DaqError as exc:
            task.close()
            raise NidaqError(f"cannot start {c.device} ({', '.join(c.channels)}): {exc}. "
                             "Check the device name in NI MAX and the USB cable.") from exc
        self._task, self._reader = task, reader
        self._event(LinkEvent(time.monotonic(), LinkState.CONNECTED, self.name))

    def _run(self) -> None:
        while self._running and self._task is None:
            time.sleep(RETRY_S)
            try:
                if self._running:
                    self.open_task()
            except NidaqError as exc:
                self._event(LinkEvent(time.monotonic(), LinkState.DISCONNECTED,
                                      f"{self.name}: {exc}; retrying every {RETRY_S:g} s"))
        if not self._running:
            return
        import nidaqmx
        c = self.config
        n_ch, block = len(c.channels), c.read_block
        buf = np.zeros((n_ch, block), dtype=np.float64)
        index = 0
        while self._running:
            try:
                got = self._reader.read_many_sample(buf, number_of_samples_per_channel=block, timeout=2.0)
            except nidaqmx.errors.DaqError as exc:
                if self._running:
                    self._event(LinkEvent(time.monotonic(), LinkState.DISCONNECTED, f"{self.name}: {exc}"))
                return
            now = time.monotonic()
            got = int(got or block)
            t_dev = (index + np.arange(got)) / c.rate_hz
            index += got
            self._rate.add(t_dev)
            with self._status_lock:
                self._status.frames += got
                self._status.rate_hz = self._rate.rate()
            self._emit(RawBlock(seq=np.full(got, -1), t_device_s=t_dev,
                                t_host_s=now - (got - 1 - np.arange(got)) / c.rate_hz,
                                values=buf[:, :got].T.copy(), status=np.zeros((got, 4), np.uint8),
                                board_total_n=np.full(got, np.nan)))

    def conversion(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(4), np.asarray(self.config.scale_n_per_v, dtype=float)

    def close(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=3.0)
        if self._task is not None:
            try:
                self._task.stop()
            finally:
                self._task.close()
                self._task = None
        self._event(LinkEvent(time.monotonic(), LinkState.CLOSED))
