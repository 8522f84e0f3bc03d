"""Force profiles for the board emulator: what the "hand" does, as per-cell newtons over time."""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from robopatient.errors import RobopatientError
from robopatient.reference_format import read_trace


def cell_weights(cop_mm: tuple[float, float], cell_positions_mm: list[list[float]]) -> np.ndarray:
    """Share of a point load at `cop_mm` carried by each corner cell (bilinear, sums to 1).

    Statics of a rigid plate on four corner supports: the inverse of the centre-of-pressure
    formula x = sum(F_i x_i) / sum(F_i) for this layout.
    """
    pos = np.asarray(cell_positions_mm, dtype=float)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    u, v = np.clip((np.asarray(cop_mm) - lo) / (hi - lo), 0.0, 1.0)
    w = []
    for x, y in pos:
        wu = u if x > (lo[0] + hi[0]) / 2 else 1 - u
        wv = v if y > (lo[1] + hi[1]) / 2 else 1 - v
        w.append(wu * wv)
    return np.asarray(w)


class Profile(Protocol):
    def force_at(self, t_s: float) -> np.ndarray:
        """Per-cell force in N (shape (4,)) at emulator time t_s."""


@dataclass
class Rest:
    def force_at(self, t_s: float) -> np.ndarray:
        return np.zeros(4)


@dataclass
class Press:
    """A scripted press: rest, smooth rise to `peak_n`, hold, smooth release; optionally repeated."""

    peak_n: float = 15.0
    start_s: float = 1.0
    rise_s: float = 0.8
    hold_s: float = 1.0
    release_s: float = 0.6
    period_s: float = 0.0  # > 0: repeat every period_s
    weights: tuple[float, float, float, float] = (0.25, 0.25, 0.25, 0.25)

    def total_at(self, t_s: float) -> float:
        t = t_s - self.start_s
        if self.period_s > 0 and t > 0:
            t %= self.period_s
        if t <= 0:
            return 0.0
        ramp = lambda x: 0.5 - 0.5 * np.cos(np.pi * min(max(x, 0.0), 1.0))  # noqa: E731
        if t < self.rise_s:
            return self.peak_n * ramp(t / self.rise_s)
        t -= self.rise_s
        if t < self.hold_s:
            return self.peak_n
        t -= self.hold_s
        if t < self.release_s:
            return self.peak_n * (1 - ramp(t / self.release_s))
        return 0.0

    def force_at(self, t_s: float) -> np.ndarray:
        return self.total_at(t_s) * np.asarray(self.weights)


def _default_cells() -> list[list[float]]:
    from robopatient.config import PlateConfig
    return PlateConfig().cell_positions_mm


def press_at(x_mm: float, y_mm: float, cell_positions_mm: list[list[float]] | None = None, **kwargs) -> Press:
    """A Press whose centre of pressure is (x_mm, y_mm) on the plate."""
    return Press(weights=tuple(cell_weights((x_mm, y_mm), cell_positions_mm or _default_cells())), **kwargs)


class Presses:
    """A sequence of presses (each with its own start, force and position): a hand examining.

    Presses should not overlap; where they do, their forces add."""

    def __init__(self, presses: list[Press], offset_s: float = 0.0):
        self.presses = sorted(presses, key=lambda p: p.start_s)
        self.offset_s = offset_s  # emulator time of t = 0 of the script
        self._starts = np.array([p.start_s for p in self.presses])
        self._ends = np.array([p.start_s + p.rise_s + p.hold_s + p.release_s for p in self.presses])
        # the latest end among the presses so far: presses before the first index where it
        # reaches t have all ended, so a sample looks at the few presses near t, not at all of them
        self._ended_by = np.maximum.accumulate(self._ends) if len(self._ends) else self._ends

    @property
    def end_s(self) -> float:
        return float(self._ends.max()) if len(self._ends) else 0.0

    def force_at(self, t_s: float) -> np.ndarray:
        t = t_s - self.offset_s
        lo = int(np.searchsorted(self._ended_by, t, "left"))
        hi = int(np.searchsorted(self._starts, t, "right"))
        out = np.zeros(4)
        for i in range(lo, hi):
            if self._ends[i] >= t:
                out += self.presses[i].force_at(t)
        return out


class TraceProfile:
    """A recorded total-force trace (reference format), spread over the cells; loops if asked.

    The study's traces are floored at 1 N at rest; samples at the floor become 0 N so the
    emulated plate rests like a real tared plate, and the pipeline's floor puts them back.
    """

    def __init__(self, path: str | Path, weights=(0.25, 0.25, 0.25, 0.25), loop: bool = True,
                 floor_n: float = 1.0):
        trace = read_trace(path)
        self.t = trace.time_s - trace.time_s[0]
        self.f = np.where(trace.force_n <= floor_n, 0.0, trace.force_n)
        self.weights = np.asarray(weights)
        self.loop = loop
        self.duration = float(self.t[-1]) if len(self.t) > 1 else 0.0

    def force_at(self, t_s: float) -> np.ndarray:
        if self.loop and self.duration > 0:
            t_s %= self.duration
        return float(np.interp(t_s, self.t, self.f)) * self.weights


class LiveProfile:
    """Force driven live through an API (the kiosk demo: mouse button or space bar).

    `set_pressed(True)` makes the force rise toward `press_target_n` like a hand pressing into
    silicone (first-order approach), `False` lets it fall back; `set_force` sets a target directly.
    Thread-safe: the UI thread sets, the emulator thread reads.
    """

    def __init__(self, press_target_n: float = 22.0, rise_tau_s: float = 0.6, fall_tau_s: float = 0.25,
                 weights=(0.25, 0.25, 0.25, 0.25), cell_positions_mm: list[list[float]] | None = None):
        self.press_target_n = press_target_n
        self.cell_positions_mm = cell_positions_mm or _default_cells()
        self.rise_tau_s, self.fall_tau_s = rise_tau_s, fall_tau_s
        self.weights = np.asarray(weights, dtype=float)
        self._target = 0.0
        self._force = 0.0
        self._t_last: float | None = None
        self._lock = threading.Lock()

    def set_pressed(self, pressed: bool, x_mm: float | None = None, y_mm: float | None = None) -> None:
        """Press or release; with a position, the press moves there (plate mm; the teaching
        screen's mouse on the abdomen map). No position: the current one (initially the centre)."""
        if x_mm is not None and y_mm is not None:
            self.set_position(x_mm, y_mm)
        self.set_force(self.press_target_n if pressed else 0.0)

    def set_position(self, x_mm: float, y_mm: float) -> None:
        self.set_weights(cell_weights((float(x_mm), float(y_mm)), self.cell_positions_mm))

    def set_force(self, total_n: float) -> None:
        with self._lock:
            self._target = max(0.0, float(total_n))

    def set_weights(self, weights) -> None:
        with self._lock:
            self.weights = np.asarray(weights, dtype=float)

    def force_at(self, t_s: float) -> np.ndarray:
        with self._lock:
            if self._t_last is not None and t_s > self._t_last:
                tau = self.rise_tau_s if self._target > self._force else self.fall_tau_s
                self._force += (self._target - self._force) * (1 - np.exp(-(t_s - self._t_last) / tau))
            self._t_last = t_s
            return self._force * self.weights


def parse_profile(spec: str) -> Profile:
    """`rest`, `press[:peak_n[:period_s]][@x_mm,y_mm]`, `trace:FILE` or `live` (from the command line)."""
    name, _, arg = spec.partition(":")
    if name.startswith("press@"):
        name, arg = "press", "@" + name.split("@", 1)[1] + (":" + arg if arg else "")
    if name == "rest":
        return Rest()
    if name == "press":
        arg, _, at = arg.partition("@")
        try:
            parts = [float(x) for x in arg.split(":") if x] if arg else []
            x, y = (float(v) for v in at.split(",")) if at else (0.0, 0.0)
        except ValueError:  # not numbers, or not two of them after @
            raise RobopatientError(f"force profile {spec!r}: expected press[:PEAK_N[:PERIOD_S]][@X,Y] "
                                   "with numbers") from None
        if not all(math.isfinite(v) for v in (*parts, x, y)):
            raise RobopatientError(f"force profile {spec!r}: the numbers must be finite")
        peak_n, period_s = parts[0] if parts else 15.0, parts[1] if len(parts) > 1 else 4.0
        if at:
            return press_at(x, y, peak_n=peak_n, period_s=period_s)
        return Press(peak_n=peak_n, period_s=period_s)
    if name == "trace":
        return TraceProfile(arg)
    if name == "live":
        return LiveProfile()
    raise RobopatientError(f"unknown force profile {spec!r}; use rest, press[:PEAK[:PERIOD]][@X,Y], trace:FILE or live")


def force_script(profile: Profile, duration_s: float, step_s: float = 0.01) -> str:
    """A profile as the simulated board's force script: lines `t F1 F2 F3 F4` (s, N), which
    hardware/sim plays (`--script FILE` or the `play FILE` control line) with linear steps."""
    lines = ["# t  F1 F2 F3 F4 (s, N)"]
    for t in np.arange(0.0, duration_s + step_s / 2, step_s):
        f = np.maximum(profile.force_at(float(t)), 0.0)
        lines.append(f"{t:.3f} " + " ".join(f"{v:.4f}" for v in f))
    return "\n".join(lines) + "\n"
