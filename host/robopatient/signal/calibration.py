"""Per-cell conversion to newtons, tare, and the calibration fit from known weights."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class ConvertingSource(Protocol):
    """What the pipeline needs of a source (`sources.Source` has it): its units-to-newtons
    conversion and whether its values are already processed."""

    processed: bool

    def conversion(self) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class Calibration:
    """newtons_i = (value_i - offset_i) * n_per_unit_i, per cell."""

    offset: np.ndarray  # (4,) in source units
    n_per_unit: np.ndarray  # (4,) N per count or per volt

    @staticmethod
    def identity() -> "Calibration":
        return Calibration(np.zeros(4), np.ones(4))

    @staticmethod
    def of_source(source: ConvertingSource) -> Calibration:
        """The source's own conversion (board INFO, NI-DAQ N/V scales, identity for newtons)."""
        offset, n_per_unit = source.conversion()
        return Calibration(np.asarray(offset, dtype=float), np.asarray(n_per_unit, dtype=float))

    def apply(self, values: np.ndarray) -> np.ndarray:
        return (values - self.offset) * self.n_per_unit

    def with_tare(self, rest_values: np.ndarray) -> "Calibration":
        """Offsets from a rest period: the per-cell mean of `rest_values` (n, 4)."""
        return Calibration(np.asarray(rest_values, dtype=float).mean(axis=0), self.n_per_unit)

    def as_dict(self) -> dict:
        return {"offset": self.offset.tolist(), "n_per_unit": self.n_per_unit.tolist()}


@dataclass(frozen=True)
class CellFit:
    """Linear fit of one cell: value = offset + units_per_n * force."""

    units_per_n: float
    offset: float
    r2: float
    max_residual_n: float


def fit_cell(weights_kg: list[float], readings: list[float], rest_reading: float | None = None,
             gravity: float = 9.80665) -> CellFit:
    """Least-squares line through (force, reading) for the known weights on one cell.

    The reference procedure: 0.5, 1.0 and 1.5 kg on each cell; the rest reading (0 kg) is
    included when given. Raises ValueError when the fit is degenerate.
    """
    forces = np.asarray(weights_kg, dtype=float) * gravity
    values = np.asarray(readings, dtype=float)
    if rest_reading is not None:
        forces, values = np.append(0.0, forces), np.append(rest_reading, values)
    if len(forces) < 2 or np.ptp(forces) == 0:
        raise ValueError("a calibration fit needs at least two different known weights")
    slope, offset = np.polyfit(forces, values, 1)
    if np.ptp(values) == 0 or not np.isfinite(slope):
        raise ValueError("the cell's reading does not change with the weight: check its wiring")
    pred = offset + slope * forces
    ss_res = float(np.sum((values - pred) ** 2))
    ss_tot = float(np.sum((values - values.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 0.0
    return CellFit(float(slope), float(offset), r2, float(np.max(np.abs(values - pred)) / abs(slope)))
