import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robopatient.config import PlateConfig, SignalConfig
from robopatient.signal import Calibration, Pipeline, fit_cell, moving_average_time
from robopatient.sources import RawBlock
from robopatient.sources.emulator.profiles import Press, cell_weights


def block(t, cells) -> RawBlock:
    n = len(t)
    return RawBlock(np.arange(n), np.asarray(t, float), np.zeros(n), np.asarray(cells, float),
                    np.zeros((n, 4), np.uint8), np.full(n, np.nan))


def press_cells(rate_hz: float, weights=(0.4, 0.3, 0.2, 0.1), duration=4.0):
    press = Press(peak_n=18.0, start_s=0.5, rise_s=0.6, hold_s=1.0, release_s=0.5, weights=weights)
    t = np.arange(0, duration, 1 / rate_hz)
    return t, np.array([press.force_at(x) for x in t])


def test_same_press_at_1khz_and_80hz_gives_the_same_filtered_total():
    t_fast, c_fast = press_cells(1000.0)
    t_slow, c_slow = press_cells(80.0)
    fast = Pipeline().process(block(t_fast, c_fast))
    slow = Pipeline().process(block(t_slow, c_slow))
    # Compare at the instants both rates sample (every 25 ms). Between them, the per-cell
    # dead-band is a 0.5 N step that the two rates cross a sample apart, by design.
    ms = np.round(t_slow * 1000).astype(int)
    same = np.abs(t_slow * 1000 - ms) < 1e-6
    assert same.sum() > 150
    assert np.max(np.abs(fast.filtered_n[ms[same]] - slow.filtered_n[same])) < 0.5
    # A 20-*sample* window at 80 Hz (250 ms) would not pass: the time window is what matters.
    by_samples = Pipeline(SignalConfig(moving_average_s=20 / 80)).process(block(t_slow, c_slow))
    assert np.max(np.abs(fast.filtered_n[ms[same]] - by_samples.filtered_n[same])) > 0.5


def test_moving_average_has_20_samples_at_1khz():
    t = np.arange(100) / 1000.0
    x = np.arange(100, dtype=float)[:, None]
    out = moving_average_time(t, x, 0.020)
    assert out[50, 0] == pytest.approx(np.mean(np.arange(31, 51)))
    assert out[0, 0] == 0.0 and out[5, 0] == pytest.approx(2.5)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(1, 97), min_size=1, max_size=20))
def test_block_boundaries_do_not_change_the_result(cuts):
    t, cells = press_cells(500.0, duration=2.0)
    whole = Pipeline().process(block(t, cells))
    p, parts, i = Pipeline(), [], 0
    for n in cuts * 20:
        if i >= len(t):
            break
        parts.append(p.process(block(t[i:i + n], cells[i:i + n])))
        i += n
    if i < len(t):
        parts.append(p.process(block(t[i:], cells[i:])))
    np.testing.assert_allclose(np.concatenate([b.filtered_n for b in parts]), whole.filtered_n, atol=1e-9)
    np.testing.assert_allclose(np.concatenate([b.dfdt_n_per_s for b in parts]), whole.dfdt_n_per_s, atol=1e-6)


def test_dead_band_per_cell_and_floor():
    t = np.arange(50) / 1000.0
    cells = np.tile([0.4, -0.45, 0.3, 0.2], (50, 1))  # each inside +-0.5 N: all zeroed
    out = Pipeline().process(block(t, cells))
    assert np.all(out.filtered_n == 1.0)  # floored at 1 N, although the raw sum is 0.45 N
    assert np.isnan(out.cop_mm).all()
    cells[:, 0] = 3.0
    out = Pipeline().process(block(t, cells))
    assert out.filtered_n[-1] == pytest.approx(3.0)


def test_centre_of_pressure_finds_the_load():
    plate = PlateConfig()
    w = cell_weights((40.0, -70.0), plate.cell_positions_mm)
    t = np.arange(100) / 1000.0
    out = Pipeline(plate=plate).process(block(t, np.tile(10.0 * w, (100, 1))))
    np.testing.assert_allclose(out.cop_mm[-1], [40.0, -70.0], atol=1e-6)


def test_calibration_and_tare():
    rng = np.random.default_rng(1)
    offsets, cpn = np.array([8000.0, -12000, 500, 0]), np.array([2200.0, 2100, 2300, 2000])
    t = np.arange(0, 3, 1 / 80)
    load = np.where(t[:, None] > 2.2, 5.0, 0.0) * np.ones(4)
    counts = offsets + cpn * load + rng.normal(0, 0.05, (len(t), 4)) * cpn
    p = Pipeline(calibration=Calibration(np.zeros(4), 1 / cpn))
    p.start_tare(2.0)
    p.process(block(t[:100], counts[:100]))
    assert p.taring
    out = p.process(block(t[100:], counts[100:]))
    assert not p.taring
    np.testing.assert_allclose(p.calibration.offset, offsets, atol=0.05 * cpn.max())
    assert out.filtered_n[-1] == pytest.approx(20.0, abs=0.5)


def test_fit_cell_recovers_scale_from_known_weights():
    g = 9.80665
    readings = [500 + 2200 * m * g for m in (0.5, 1.0, 1.5)]
    fit = fit_cell([0.5, 1.0, 1.5], readings, rest_reading=500.0)
    assert fit.units_per_n == pytest.approx(2200) and fit.offset == pytest.approx(500)
    assert fit.r2 == pytest.approx(1.0)
    with pytest.raises(ValueError, match="two different"):
        fit_cell([1.0, 1.0], [3.0, 3.0])
    with pytest.raises(ValueError, match="does not change"):
        fit_cell([0.5, 1.0], [7.0, 7.0])


def test_dfdt_of_a_ramp():
    t = np.arange(0, 1, 0.001)
    cells = np.repeat((10.0 * t)[:, None] / 4 + 1, 4, axis=1)  # 10 N/s, well above the dead-band
    out = Pipeline().process(block(t, cells))
    assert out.dfdt_n_per_s[500] == pytest.approx(10.0, rel=1e-3)
