"""The force pipeline shared by every source, vectorised over blocks and stateful across them.

Steps (defaults reproduce the reference processing):
  calibrate (source units -> N per cell) -> tare (optional, per-cell rest mean)
  -> moving average over a TIME window (20 ms; 20 samples at 1 kHz, 2 at 80 Hz)
  -> dead-band per cell (|F| < 0.5 N -> 0) -> total = sum -> floor (1 N)
  -> centre of pressure (NaN while the total is at the floor) and dF/dt.
The centre of pressure is taken from the averaged cells *before* the dead-band: a lightly loaded
corner cell (a press near the opposite corner) flickering across the dead-band would otherwise
make it jump by centimetres; the dead-band is for the resting total.
A source whose values are already processed (replay of the study's traces) passes through:
its filtered total is the recorded value itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robopatient.blocks import RawBlock
from robopatient.config import Config, PlateConfig, SignalConfig
from robopatient.signal.calibration import Calibration, ConvertingSource


@dataclass
class ForceBlock:
    """n processed samples; arrays of shape (n,) or (n, 4) / (n, 2)."""

    seq: np.ndarray
    t_device_s: np.ndarray
    t_host_s: np.ndarray
    cells_n: np.ndarray  # calibrated and tared, unfiltered
    total_n: np.ndarray  # sum of cells_n
    cells_filtered_n: np.ndarray  # after moving average and dead-band
    filtered_n: np.ndarray  # sum of filtered cells, floored: the force the session uses
    cop_mm: np.ndarray  # (n, 2) from the averaged cells before the dead-band; NaN while filtered_n is at the floor
    dfdt_n_per_s: np.ndarray
    status: np.ndarray  # (n, 4) per-cell status bits

    def __len__(self) -> int:
        return len(self.t_device_s)

    def frame(self, i: int) -> "ForceFrame":
        return ForceFrame(float(self.t_device_s[i]), float(self.t_host_s[i]), self.cells_n[i].copy(),
                          float(self.total_n[i]), float(self.filtered_n[i]), self.cop_mm[i].copy(),
                          int(self.seq[i]))


@dataclass(frozen=True)
class ForceFrame:
    t_device_s: float
    t_host_s: float
    cells_n: np.ndarray
    total_n: float
    filtered_n: float
    cop_mm: np.ndarray
    seq: int = -1


def moving_average_time(t: np.ndarray, x: np.ndarray, window_s: float) -> np.ndarray:
    """Causal mean of the samples with time in (t_i - window, t_i], per column of x.

    Pure function over a contiguous history; the streaming class below keeps the tail.
    """
    if window_s <= 0 or len(t) == 0:
        return x.copy()
    csum = np.vstack([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    # Half a microsecond of slack so that a 1 kHz clock gives exactly 20 samples in 20 ms.
    start = np.searchsorted(t, t - window_s + 5e-7, side="left")
    idx = np.arange(1, len(t) + 1)
    counts = (idx - start).reshape((-1,) + (1,) * (x.ndim - 1))
    return (csum[idx] - csum[start]) / counts


def dead_band(x: np.ndarray, band_n: float) -> np.ndarray:
    return np.where(np.abs(x) < band_n, 0.0, x)


def centre_of_pressure(cells_n: np.ndarray, positions_mm: np.ndarray, valid: np.ndarray) -> np.ndarray:
    total = cells_n.sum(axis=1)[:, None]
    ok = valid[:, None] & (total > 0)
    # np.divide with `where` rather than np.errstate: the context manager costs more than the
    # division for the one-frame blocks of a live stream.
    return np.divide(cells_n @ positions_mm, total, out=np.full((len(total), 2), np.nan), where=ok)


class Pipeline:
    def __init__(self, signal: SignalConfig | None = None, plate: PlateConfig | None = None,
                 calibration: Calibration | None = None, processed: bool = False):
        self.config = signal or SignalConfig()
        self.positions = np.asarray((plate or PlateConfig()).cell_positions_mm, dtype=float)
        self.calibration = calibration or Calibration.identity()
        self.processed = processed
        self._hist_t = np.empty(0)
        self._hist_x = np.empty((0, 4))
        self._hist_total_t = np.empty(0)
        self._hist_total = np.empty(0)
        self._tare_s: float | None = None
        self._tare_values: list[np.ndarray] = []
        self._tare_t0: float | None = None

    # ---------------------------------------------------------------- tare

    def start_tare(self, duration_s: float | None = None) -> None:
        """Collect the next `duration_s` (default: config tare_s) of data as the no-load offset."""
        self._tare_s = self.config.tare_s if duration_s is None else duration_s
        self._tare_values, self._tare_t0 = [], None

    @property
    def taring(self) -> bool:
        return self._tare_s is not None

    def _collect_tare(self, raw: RawBlock) -> None:
        if self._tare_t0 is None and len(raw):
            self._tare_t0 = float(raw.t_device_s[0])
        if self._tare_t0 is None or self._tare_s is None:
            return
        keep = raw.t_device_s < self._tare_t0 + self._tare_s
        self._tare_values.append(raw.values[keep])
        if not keep.all():
            self.calibration = self.calibration.with_tare(np.vstack(self._tare_values))
            self._tare_s = None
            self.reset_filters()

    def reset_filters(self) -> None:
        """Forget filter history (after a tare or a link gap)."""
        self._hist_t = np.empty(0)
        self._hist_x = np.empty((0, 4))
        self._hist_total_t = np.empty(0)
        self._hist_total = np.empty(0)

    # ---------------------------------------------------------------- processing

    def _with_history(self, hist_t, hist_x, t, x, keep_s):
        all_t = np.concatenate([hist_t, t])
        all_x = np.concatenate([hist_x, x])
        n_hist = len(hist_t)
        cut = np.searchsorted(all_t, all_t[-1] - keep_s, side="left") if len(all_t) else 0
        return all_t, all_x, n_hist, all_t[cut:], all_x[cut:]

    def process(self, raw: RawBlock) -> ForceBlock:
        if self.taring:
            self._collect_tare(raw)
        c = self.config
        t = raw.t_device_s
        if self.processed:
            cells = raw.values.astype(float)
            total = cells.sum(axis=1)
            smoothed, cells_f, filtered = cells, cells, total
        else:
            cells = self.calibration.apply(raw.values)
            total = cells.sum(axis=1)
            all_t, all_x, n_hist, self._hist_t, self._hist_x = self._with_history(
                self._hist_t, self._hist_x, t, cells, c.moving_average_s)
            smoothed = moving_average_time(all_t, all_x, c.moving_average_s)[n_hist:]
            cells_f = dead_band(smoothed, c.dead_band_n)
            filtered = np.maximum(cells_f.sum(axis=1), c.floor_n)
        cop = centre_of_pressure(smoothed, self.positions, filtered > c.floor_n)
        # dF/dt over a short time window: the slope from the sample one window back.
        all_t, all_f, n_hist, self._hist_total_t, self._hist_total = self._with_history(
            self._hist_total_t, self._hist_total, t, filtered, c.dfdt_window_s)
        back = np.searchsorted(all_t, all_t - c.dfdt_window_s, side="left")[n_hist:]
        dt = all_t[n_hist:] - all_t[back]
        dfdt = np.divide(all_f[n_hist:] - all_f[back], dt, out=np.zeros_like(dt), where=dt > 0)
        return ForceBlock(raw.seq, t, raw.t_host_s, cells, total, cells_f, filtered, cop, dfdt, raw.status)


def make_pipeline(config: Config, source: ConvertingSource) -> Pipeline:
    """The pipeline for `source`: its own conversion to newtons, pass-through if already processed."""
    return Pipeline(config.signal, config.plate, Calibration.of_source(source), processed=source.processed)
