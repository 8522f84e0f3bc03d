"""The plate calibration procedure as an explicit sequence of steps (no Qt).

Reference procedure: a no-load tare, then 0.5, 1.0 and 1.5 kg on each cell in turn; a line
through (force, reading) per cell gives its scale. The wizard window walks these steps; this
module holds the order, the readings and the fits, so it can be tested without a window.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from robopatient.errors import RobopatientError
from robopatient.signal.calibration import CellFit, fit_cell

CELL_NAMES = ("front-left", "front-right", "back-right", "back-left")  # hardware/README.md order


class CellFitError(RobopatientError):
    """A cell's readings give no usable line; `cell` (0..3) says which to redo."""

    def __init__(self, cell: int, message: str):
        super().__init__(f"cell {cell + 1} ({CELL_NAMES[cell]}): {message}")
        self.cell = cell


class StepKind(enum.Enum):
    TARE = "tare"  # no load: the board (or host) takes its zero
    REST = "rest"  # no load: the rest reading that anchors every fit
    WEIGHT = "weight"  # a known weight on one cell
    REVIEW = "review"  # all readings in: fits shown, save to the board
    DONE = "done"


@dataclass(frozen=True)
class Step:
    kind: StepKind
    cell: int | None = None  # 0..3
    weight_kg: float | None = None

    def weight_on_cell(self) -> tuple[int, float]:
        """(cell, weight) of a WEIGHT step."""
        if self.cell is None or self.weight_kg is None:
            raise ValueError(f"the {self.kind.value} step puts no weight on a cell")
        return self.cell, self.weight_kg

    def instruction(self) -> str:
        if self.kind is StepKind.TARE:
            return "Remove everything from the plate, then press Tare."
        if self.kind is StepKind.REST:
            return "Leave the plate empty and press Capture to record its rest reading."
        if self.kind is StepKind.WEIGHT:
            cell, weight_kg = self.weight_on_cell()
            return (f"Place {weight_kg:g} kg on cell {cell + 1} ({CELL_NAMES[cell]} corner), "
                    "wait until it is still, then press Capture.")
        if self.kind is StepKind.REVIEW:
            return "Check the fits below, then save the scales to the board."
        return "Calibration saved."


class CalibrationProcedure:
    """Steps: tare, rest, then every weight on every cell, review, done."""

    def __init__(self, weights_kg: list[float], gravity: float = 9.80665, cells: int = 4, min_r2: float = 0.98):
        if not weights_kg or any(w <= 0 for w in weights_kg):
            raise ValueError(f"calibration weights must be positive, got {weights_kg}")
        self.weights_kg = list(weights_kg)
        self.gravity = gravity
        self.steps = ([Step(StepKind.TARE), Step(StepKind.REST)]
                      + [Step(StepKind.WEIGHT, c, w) for c in range(cells) for w in self.weights_kg]
                      + [Step(StepKind.REVIEW), Step(StepKind.DONE)])
        self.index = 0
        self.rest: np.ndarray | None = None  # (cells,) mean raw reading at rest
        self.readings: dict[tuple[int, float], float] = {}  # (cell, kg) -> mean raw reading of that cell
        self.cells = cells
        self.min_r2 = min_r2

    @property
    def step(self) -> Step:
        return self.steps[self.index]

    def tared(self) -> None:
        self._expect(StepKind.TARE)
        self.index += 1

    def record(self, mean_values: np.ndarray) -> None:
        """The mean raw per-cell reading captured for the current REST or WEIGHT step."""
        step = self.step
        values = np.asarray(mean_values, dtype=float)
        if values.shape != (self.cells,) or not np.all(np.isfinite(values)):
            raise RobopatientError(f"a capture must give {self.cells} finite readings, got {values!r}")
        if step.kind is StepKind.REST:
            self.rest = values
        elif step.kind is StepKind.WEIGHT:
            cell, weight_kg = step.weight_on_cell()
            self.readings[(cell, weight_kg)] = float(values[cell])
        else:
            raise ValueError(f"nothing to capture in the {step.kind.value} step")
        self.index += 1

    def back(self) -> None:
        """Redo the previous capture (a weight slipped, a wrong corner)."""
        if self.index > 1 and self.step.kind is not StepKind.DONE:
            self.index -= 1

    def fits(self) -> list[CellFit]:
        """One linear fit per cell; raises ValueError naming the cell if its fit is degenerate."""
        if self.rest is None:
            raise ValueError("no rest reading yet")
        out = []
        for c in range(self.cells):
            readings = [self.readings[(c, w)] for w in self.weights_kg]
            try:
                fit = fit_cell(self.weights_kg, readings, float(self.rest[c]), self.gravity)
            except ValueError as exc:
                raise CellFitError(c, str(exc)) from exc
            # A weight left off or put on the wrong corner leaves the line far from the points.
            if fit.r2 < self.min_r2:
                raise CellFitError(c, f"the readings do not follow the weights (r² = {fit.r2:.3f} < "
                                      f"{self.min_r2}); redo its weights")
            out.append(fit)
        return out

    def redo_cell(self, cell: int) -> None:
        """Go back to the first weight of `cell`."""
        self.index = next(i for i, s in enumerate(self.steps) if s.kind is StepKind.WEIGHT and s.cell == cell)

    def saved(self) -> None:
        self._expect(StepKind.REVIEW)
        self.index += 1

    def _expect(self, kind: StepKind) -> None:
        if self.step.kind is not kind:
            raise ValueError(f"expected the {kind.value} step, at {self.step.kind.value}")
