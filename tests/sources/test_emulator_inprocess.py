"""The in-process emulator on a virtual clock, and device-clock unwrapping."""

import numpy as np
import pytest

from robopatient.clock import VirtualClock
from robopatient.config import Config, config_from_dict
from robopatient.signal import make_pipeline
from robopatient.sources import LinkState, RawBlock, open_source
from robopatient.sources.emulator.profiles import LiveProfile, Press
from robopatient.sources.framed import DeviceClock


def run_virtual(src, clock, seconds, dt=0.01):
    blocks = []
    for _ in range(int(seconds / dt)):
        clock.advance(dt)
        if (b := src.read()) is not None:
            blocks.append(b)
    return blocks


def test_scripted_press_through_the_pipeline_on_a_virtual_clock():
    clock = VirtualClock()
    config = config_from_dict({"acquisition": {"emulator": {"rate_hz": 1000}}})
    src = open_source(config, "emulator", profile=Press(peak_n=12.0, start_s=0.5), clock=clock)
    src.start()
    run_virtual(src, clock, 0.2)
    pipe = make_pipeline(config, src)
    force = [pipe.process(b) for b in run_virtual(src, clock, 3.0)]
    src.close()
    total = np.concatenate([f.filtered_n for f in force])
    assert total[0] == 1.0  # at rest: the floor
    assert total.max() == pytest.approx(12.0, abs=0.3)  # the board's calibration is applied
    assert 2500 < len(total) < 3100


def test_live_profile_rises_on_press_and_falls_on_release():
    clock = VirtualClock()
    live = LiveProfile()
    config = Config()
    src = open_source(config, "emulator", profile=live, clock=clock)
    src.start()
    pipe = make_pipeline(config, src)
    live.set_pressed(True)
    pressed = np.concatenate([pipe.process(b).filtered_n for b in run_virtual(src, clock, 2.0)])
    live.set_pressed(False)
    released = np.concatenate([pipe.process(b).filtered_n for b in run_virtual(src, clock, 2.0)])
    src.close()
    assert pressed[5] < 5 < pressed[-1] and pressed[-1] > 18
    assert np.all(np.diff(pressed[10:]) > -0.5)  # rises (noise aside)
    assert released[-1] == 1.0


def test_unplugged_emulator_reconnects_and_time_continues():
    clock = VirtualClock()
    src = open_source(Config(), "emulator", clock=clock)
    src.start()
    first = RawBlock.concat(run_virtual(src, clock, 1.0))
    src.emulator.unplug(0.5)
    second = RawBlock.concat(run_virtual(src, clock, 2.0))
    events = src.events()
    src.close()
    assert [e.state for e in events if e.state != LinkState.CLOSED][-2:] == [LinkState.DISCONNECTED,
                                                                            LinkState.CONNECTED]
    gap = second.t_device_s[0] - first.t_device_s[-1]
    assert 0.4 < gap < 1.0  # the rebooted board's clock restarted; the host continues it
    assert src.status().reconnects == 1


def test_device_clock_unwraps_the_32_bit_microsecond_counter():
    clock = DeviceClock()
    a = clock.seconds(np.array([2**32 - 20_000, 2**32 - 10_000]))
    b = clock.seconds(np.array([0, 10_000, 20_000]))
    t = np.concatenate([a, b])
    np.testing.assert_allclose(np.diff(t), 0.01)


def test_emulator_plays_a_recorded_study_trace(study_data):
    from robopatient.reference_format import read_trace
    from robopatient.sources.emulator.profiles import TraceProfile
    path = study_data / "S6" / "Female" / "T10 S6.txt"
    recorded = read_trace(path).force_n
    clock = VirtualClock()
    config = config_from_dict({"acquisition": {"emulator": {"rate_hz": 1000, "noise_n": 0.0}}})
    src = open_source(config, "emulator", profile=TraceProfile(path, loop=False), clock=clock)
    src.start()
    pipe = make_pipeline(config, src)
    total = np.concatenate([pipe.process(b).filtered_n for b in run_virtual(src, clock, 3.0)])
    src.close()
    # Re-processed (moving average again, 1 kHz board): peak within the dead-band of the original.
    assert total.max() == pytest.approx(recorded.max(), abs=0.6)


def test_device_clock_continues_after_a_board_reboot():
    clock = DeviceClock()
    a = clock.seconds(np.array([5_000_000, 5_012_500]))
    b = clock.seconds(np.array([12_500, 25_000]))  # rebooted: its clock restarted near 0
    assert b[0] > a[-1] and b[1] - b[0] == pytest.approx(0.0125)


class _Injecting:
    """The emulator's byte stream with extra wire bytes spliced in at the next read."""

    def __init__(self, inner):
        self.inner, self.extra = inner, b""

    def open(self):
        self.inner.open()

    def read(self, timeout):
        data, self.extra = self.inner.read(timeout) + self.extra, b""
        return data

    def write(self, data):
        self.inner.write(data)

    def close(self):
        self.inner.close()


@pytest.mark.parametrize("bad", [0.0, float("nan"), float("inf")])
def test_board_info_with_a_nonsense_scale_is_refused_and_the_last_good_one_kept(bad):
    import json

    from robopatient.protocol import Info, encode
    from robopatient.sources.framed import FramedSource
    clock = VirtualClock()
    emu = open_source(Config(), "emulator", profile=Press(peak_n=12.0, start_s=0.3), clock=clock)
    wire = _Injecting(emu.transport)
    src = FramedSource(wire, name="board", rate_hz=80, clock=clock)
    src.start()
    run_virtual(src, clock, 0.2)
    good = src.status().info
    assert good is not None and src.status().calibration_refused == 0
    pipe_before = make_pipeline(Config(), src)
    wire.extra = encode(Info(seq=99, offsets=(0, 0, 0, 0), scales=(2180.0, bad, 2205.0, 2195.0)))
    run_virtual(src, clock, 0.1)
    st = src.status()
    assert st.info == good and st.calibration_refused == 1
    assert "calibration refused (cell 2 scale is" in st.message and "last good" in st.message
    pipe = make_pipeline(Config(), src)
    np.testing.assert_array_equal(pipe.calibration.n_per_unit, pipe_before.calibration.n_per_unit)
    force = np.concatenate([pipe.process(b).filtered_n for b in run_virtual(src, clock, 1.5)])
    assert np.isfinite(force).all() and force.max() == pytest.approx(12.0, abs=0.5)
    json.loads(json.dumps(st.info, allow_nan=False))  # what goes into session.json stays JSON
    src.close()
