"""Force processing shared by every source: calibration, tare, filters, total, centre of pressure."""

from robopatient.signal.calibration import Calibration, CellFit, ConvertingSource, fit_cell
from robopatient.signal.pipeline import (
    ForceBlock,
    ForceFrame,
    Pipeline,
    centre_of_pressure,
    dead_band,
    make_pipeline,
    moving_average_time,
)

__all__ = ["Calibration", "CellFit", "ConvertingSource", "fit_cell", "ForceBlock", "ForceFrame", "Pipeline",
           "centre_of_pressure", "dead_band", "make_pipeline", "moving_average_time"]
