"""The abdomen map: where on the phantom a centre of pressure lies, in clinical regions.

Plate coordinates (mm, those of `plate.cell_positions_mm`) become body coordinates (u, v) in
[0, 1]^2: u from the patient's right edge (0) to the left (1), v from the head (0) to the feet
(1), whatever way the phantom lies on the plate. Two vertical lines (`column_edges`) and two
horizontal ones (`row_edges`) cut the nine regions; the midline and the umbilicus line cut the
quadrants. "Body mm" are the same axes in millimetres from the phantom centre (+x toward the
patient's left, +y toward the feet): cases place their sites in them.
"""

from __future__ import annotations

import math

import numpy as np

from robopatient.config import AbdomenConfig, ConfigError
from robopatient.errors import RobopatientError

# Rows from the head, the patient's right first.
REGIONS: tuple[str, ...] = ("right_hypochondrium", "epigastric", "left_hypochondrium",
                            "right_lumbar", "umbilical", "left_lumbar",
                            "right_iliac", "hypogastric", "left_iliac")
REGION_TITLES: dict[str, str] = {
    "right_hypochondrium": "Right hypochondrium", "epigastric": "Epigastrium",
    "left_hypochondrium": "Left hypochondrium", "right_lumbar": "Right lumbar (flank)",
    "umbilical": "Umbilical", "left_lumbar": "Left lumbar (flank)",
    "right_iliac": "Right iliac fossa", "hypogastric": "Hypogastrium (suprapubic)",
    "left_iliac": "Left iliac fossa",
}
QUADRANTS: tuple[str, ...] = ("RUQ", "LUQ", "RLQ", "LLQ")
# Points of the map a case site or a press can name; they follow the lab's own boundaries.
# *_costal_mcl: where a mid-clavicular line meets the costal margin, where the hand rests for
# Murphy's sign (the gallbladder fundus lies under the tip of the right ninth costal cartilage,
# on the right mid-clavicular line; McGee, Evidence-Based Physical Diagnosis). The costal margin
# at that line lies above the subcostal line (which passes through its lowest point, the tenth
# rib): COSTAL_ABOVE_SUBCOSTAL_MM above it, a judgement call for the 200 mm phantom. The point
# lies MCL_INSIDE_MM to the lateral side of the line, so that a hand held there counts in the
# hypochondrium rather than on the region boundary (a fingertip's width is ~15 mm).
LANDMARKS: tuple[str, ...] = ("right_costal_mcl", "left_costal_mcl", "umbilicus")
COSTAL_ABOVE_SUBCOSTAL_MM = 10.0
MCL_INSIDE_MM = 3.0

_EDGES = {"+x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}


class AbdomenMap:
    def __init__(self, centre_mm=(0.0, 0.0), width_mm: float = 200.0, length_mm: float = 200.0,
                 head_edge: str = "+y", patient_right: str = "-x", column_edges=(1 / 3, 2 / 3),
                 row_edges=(1 / 3, 2 / 3), umbilicus=(0.5, 0.5)):
        if head_edge not in _EDGES or patient_right not in _EDGES:
            raise ConfigError(f"teaching.abdomen: edges must be one of {', '.join(_EDGES)}")
        head, right = np.asarray(_EDGES[head_edge]), np.asarray(_EDGES[patient_right])
        if abs(float(head @ right)) > 0:
            raise ConfigError(f"teaching.abdomen: head_edge {head_edge!r} and patient_right "
                              f"{patient_right!r} must be perpendicular edges")
        for key, edges in (("column_edges", column_edges), ("row_edges", row_edges)):
            if len(edges) != 2 or not 0.0 < edges[0] < edges[1] < 1.0:
                raise ConfigError(f"teaching.abdomen.{key}: two increasing fractions strictly between 0 and 1, "
                                  f"got {list(edges)}")
        self.centre = np.asarray(centre_mm, dtype=float)
        self.size = np.array([width_mm, length_mm], dtype=float)
        # Columns of `axes`: the plate direction of increasing u (toward the patient's left) and v (feet).
        self.axes = np.column_stack([-right, -head])
        self.columns = np.asarray(column_edges, dtype=float)
        self.rows = np.asarray(row_edges, dtype=float)
        self.umbilicus = np.asarray(umbilicus, dtype=float)

    @classmethod
    def from_config(cls, config: AbdomenConfig | None = None) -> "AbdomenMap":
        c = config or AbdomenConfig()
        return cls(c.centre_mm, c.width_mm, c.length_mm, c.head_edge, c.patient_right, c.column_edges,
                   c.row_edges, c.umbilicus)

    # ------------------------------------------------------------ coordinates

    def to_body(self, x_mm, y_mm):
        """Plate mm -> body (u, v); scalars or arrays alike."""
        p = np.stack([np.asarray(x_mm, dtype=float), np.asarray(y_mm, dtype=float)], axis=-1)
        uv = 0.5 + ((p - self.centre) @ self.axes) / self.size
        return (float(uv[0]), float(uv[1])) if uv.ndim == 1 else (uv[..., 0], uv[..., 1])

    def to_plate(self, u, v):
        """Body (u, v) -> plate mm; scalars or arrays alike."""
        uv = np.stack([np.asarray(u, dtype=float), np.asarray(v, dtype=float)], axis=-1)
        p = self.centre + ((uv - 0.5) * self.size) @ self.axes.T
        return (float(p[0]), float(p[1])) if p.ndim == 1 else (p[..., 0], p[..., 1])

    def body_mm(self, xy_mm: np.ndarray) -> np.ndarray:
        """(n, 2) plate mm -> (n, 2) body mm from the phantom centre (+x patient's left, +y feet)."""
        return (np.asarray(xy_mm, dtype=float) - self.centre) @ self.axes

    def body_mm_to_plate(self, bx: float, by: float) -> tuple[float, float]:
        p = self.centre + self.axes @ np.array([bx, by], dtype=float)
        return float(p[0]), float(p[1])

    # ------------------------------------------------------------ regions

    def regions_at(self, xy_mm: np.ndarray) -> np.ndarray:
        """(n, 2) plate mm -> index into REGIONS per row; -1 off the phantom or NaN."""
        return self.regions_of_body_mm(self.body_mm(np.asarray(xy_mm, dtype=float).reshape(-1, 2)))

    def regions_of_body_mm(self, body: np.ndarray) -> np.ndarray:
        """(n, 2) body mm -> index into REGIONS per row; -1 off the phantom or NaN."""
        u = 0.5 + body[:, 0] / self.size[0]
        v = 0.5 + body[:, 1] / self.size[1]
        on = (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)  # NaN compares False: off
        col = np.searchsorted(self.columns, u, side="right")
        row = np.searchsorted(self.rows, v, side="right")
        return np.where(on, row * 3 + col, -1).astype(np.int64)

    def region_at(self, x_mm: float, y_mm: float) -> str | None:
        i = int(self.regions_at(np.array([[x_mm, y_mm]]))[0])
        return REGIONS[i] if i >= 0 else None

    def quadrant_at(self, x_mm: float, y_mm: float) -> str | None:
        if not (math.isfinite(x_mm) and math.isfinite(y_mm)):
            return None
        u, v = self.to_body(x_mm, y_mm)
        if not (0 <= u <= 1 and 0 <= v <= 1):
            return None
        upper, right = v < self.umbilicus[1], u < self.umbilicus[0]
        return ("RUQ" if right else "LUQ") if upper else ("RLQ" if right else "LLQ")

    def region_box(self, name: str) -> tuple[float, float, float, float]:
        """(u0, v0, u1, v1) of a region in body coordinates."""
        row, col = divmod(region_index(name), 3)
        us = (0.0, *self.columns, 1.0)
        vs = (0.0, *self.rows, 1.0)
        return (float(us[col]), float(vs[row]), float(us[col + 1]), float(vs[row + 1]))

    def region_centre_uv(self, name: str) -> tuple[float, float]:
        u0, v0, u1, v1 = self.region_box(name)
        return (u0 + u1) / 2, (v0 + v1) / 2

    def region_centre_mm(self, name: str) -> tuple[float, float]:
        """Centre of a region in plate mm."""
        return self.to_plate(*self.region_centre_uv(name))

    def landmark_body_mm(self, name: str) -> tuple[float, float]:
        """A landmark (LANDMARKS) in body mm, from this map's lines."""
        if name == "umbilicus":
            u, v = float(self.umbilicus[0]), float(self.umbilicus[1])
            return (u - 0.5) * float(self.size[0]), (v - 0.5) * float(self.size[1])
        if name not in ("right_costal_mcl", "left_costal_mcl"):
            raise RobopatientError(f"unknown landmark {name!r}; landmarks: {', '.join(LANDMARKS)}")
        right = name.startswith("right")
        u = float(self.columns[0] if right else self.columns[1])
        y = (float(self.rows[0]) - 0.5) * float(self.size[1]) - COSTAL_ABOVE_SUBCOSTAL_MM
        return (u - 0.5) * float(self.size[0]) + (-MCL_INSIDE_MM if right else MCL_INSIDE_MM), y

    def landmark_mm(self, name: str) -> tuple[float, float]:
        """A landmark in plate mm."""
        return self.body_mm_to_plate(*self.landmark_body_mm(name))

    def region_centre_body_mm(self, name: str) -> tuple[float, float]:
        u, v = self.region_centre_uv(name)
        return float((u - 0.5) * self.size[0]), float((v - 0.5) * self.size[1])


def region_index(name: str) -> int:
    try:
        return REGIONS.index(name)
    except ValueError:
        raise RobopatientError(f"unknown region {name!r}; regions: {', '.join(REGIONS)}") from None
