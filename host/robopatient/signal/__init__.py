"""Force processing shared by every source: calibration, tare, filters, total, centre of pressure."""

from robopatient.signal.calibration import Calibration, CellFit, fit_cell
from robopatient.signal.pipeline import (
    ForceBlock, ForceFrame, Pipeline, centre_of_pressure, dead_band, moving_average_time,
)

__all__ = ["Calibration", "CellFit", "fit_cell", "ForceBlock", "ForceFrame", "Pipeline",
           "centre_of_pressure", "dead_band", "moving_average_time"]
