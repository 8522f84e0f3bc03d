"""The abdomen map: regions at centres and near borders, every orientation, off the phantom."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from robopatient.config import AbdomenConfig, ConfigError
from robopatient.teaching.abdomen import QUADRANTS, REGIONS, AbdomenMap

EDGES = ("+x", "-x", "+y", "-y")
ORIENTATIONS = [(h, r) for h, r in itertools.product(EDGES, EDGES) if h[1] != r[1]]


def test_eight_orientations_exist():
    assert len(ORIENTATIONS) == 8


@pytest.mark.parametrize("head,right", ORIENTATIONS)
def test_each_region_centre_and_near_its_borders(head, right):
    m = AbdomenMap(centre_mm=(10.0, -5.0), width_mm=200, length_mm=180, head_edge=head, patient_right=right)
    for name in REGIONS:
        u0, v0, u1, v1 = m.region_box(name)
        assert m.region_at(*m.region_centre_mm(name)) == name
        eps = 1e-3  # a hair inside each border is still this region
        for u, v in ((u0 + eps, (v0 + v1) / 2), (u1 - eps, (v0 + v1) / 2), ((u0 + u1) / 2, v0 + eps),
                     ((u0 + u1) / 2, v1 - eps)):
            assert m.region_at(*m.to_plate(u, v)) == name
    # a hair outside the phantom on every side is off it
    for u, v in ((-0.01, 0.5), (1.01, 0.5), (0.5, -0.01), (0.5, 1.01)):
        assert m.region_at(*m.to_plate(u, v)) is None


@pytest.mark.parametrize("head,right", ORIENTATIONS)
def test_orientation_puts_the_patients_right_and_head_where_configured(head, right):
    m = AbdomenMap(head_edge=head, patient_right=right)
    axis = {"+x": (1, 0), "-x": (-1, 0), "+y": (0, 1), "-y": (0, -1)}
    hx, hy = axis[head]
    rx, ry = axis[right]
    # 80 mm toward the head edge and 80 mm toward the patient's right edge: right hypochondrium
    assert m.region_at(80 * (hx + rx), 80 * (hy + ry)) == "right_hypochondrium"
    assert m.region_at(-80 * hx + 80 * rx, -80 * hy + 80 * ry) == "right_iliac"
    assert m.region_at(-80 * hx - 80 * rx, -80 * hy - 80 * ry) == "left_iliac"
    assert m.quadrant_at(40 * (hx + rx), 40 * (hy + ry)) == "RUQ"
    assert m.quadrant_at(-40 * (hx + rx), -40 * (hy + ry)) == "LLQ"


def test_default_orientation_and_borders_in_mm():
    m = AbdomenMap.from_config(AbdomenConfig())
    # head at +y, patient's right at -x; columns at -33.3 / +33.3 mm
    assert m.region_at(-34.0, 80.0) == "right_hypochondrium"
    assert m.region_at(-32.0, 80.0) == "epigastric"
    assert m.region_at(0.0, 34.0) == "epigastric"
    assert m.region_at(0.0, 32.0) == "umbilical"
    assert m.region_at(0.0, -99.0) == "hypogastric"
    assert m.region_at(0.0, -101.0) is None
    assert m.region_at(float("nan"), 0.0) is None
    assert m.quadrant_at(float("nan"), 0.0) is None
    assert set(QUADRANTS) == {m.quadrant_at(x, y) for x in (-50, 50) for y in (-50, 50)}


def test_vectorised_lookup_and_round_trip():
    m = AbdomenMap(head_edge="-x", patient_right="-y", centre_mm=(5, 5))
    xy = np.array([m.region_centre_mm(r) for r in REGIONS] + [[np.nan, 0.0], [500.0, 0.0]])
    assert m.regions_at(xy).tolist() == list(range(9)) + [-1, -1]
    u, v = m.to_body(xy[:9, 0], xy[:9, 1])
    x, y = m.to_plate(u, v)
    assert np.allclose(np.column_stack([x, y]), xy[:9])


def test_tunable_boundaries():
    m = AbdomenMap(column_edges=(0.25, 0.75), row_edges=(0.4, 0.6))
    assert m.region_box("umbilical") == (0.25, 0.4, 0.75, 0.6)
    assert m.region_at(*m.to_plate(0.3, 0.5)) == "umbilical"


@pytest.mark.parametrize("kwargs,match", [
    ({"head_edge": "+y", "patient_right": "-y"}, "perpendicular"),
    ({"head_edge": "up"}, "edges"),
    ({"column_edges": (0.7, 0.3)}, "column_edges"),
    ({"row_edges": (0.0, 0.5)}, "row_edges"),
])
def test_bad_orientation_or_boundaries_are_refused(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        AbdomenMap(**kwargs)
