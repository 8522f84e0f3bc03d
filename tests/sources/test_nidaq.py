"""NI-DAQ source: the real nidaqmx package without its driver, and a fake Task at the API boundary."""

import time

import nidaqmx
import numpy as np
import pytest

from robopatient.config import Config
from robopatient.signal import make_pipeline
from robopatient.sources import LinkState, RawBlock
from robopatient.sources.nidaq import NidaqError, NidaqSource


def test_missing_driver_gives_a_clear_message():
    # No NI driver on this machine: the real nidaqmx.Task() raises DaqNotFoundError.
    with pytest.raises(NidaqError, match="NI-DAQmx driver is not installed"):
        NidaqSource().open_task()


def test_a_missing_driver_is_a_status_to_show_and_a_reason_to_retry(monkeypatch):
    """The kiosk's contract with a source: no exception from start(); the cause in the status, and
    acquisition begins by itself once the driver is there."""
    import robopatient.sources.nidaq as nidaq_module
    from robopatient.sources import SourceUnavailable, ensure_open

    monkeypatch.setattr(nidaq_module, "RETRY_S", 0.05)
    real_task = nidaqmx.Task
    src = NidaqSource()
    src.start()  # the real driver-less nidaqmx: DaqNotFoundError inside
    status = src.status()
    assert status.state == LinkState.DISCONNECTED
    assert "NI-DAQmx driver is not installed" in status.message and "retrying" in status.message
    with pytest.raises(SourceUnavailable, match="driver is not installed") as err:
        ensure_open(src)  # what a one-shot command reports: without the retry note
    assert "retrying" not in str(err.value)
    monkeypatch.setattr(nidaqmx, "Task", FakeTask)  # the driver "is installed" now
    monkeypatch.setattr(nidaqmx.stream_readers, "AnalogMultiChannelReader", FakeReader)
    FakeReader.fail_after = None
    deadline = time.monotonic() + 5.0
    got = None
    while got is None and time.monotonic() < deadline:
        got = src.read(0.1)
    src.close()
    assert got is not None and len(got) > 0 and nidaqmx.Task is not real_task


class FakeTask:
    """Stands in for nidaqmx.Task: records the configuration the source asks for."""

    instances: list["FakeTask"] = []

    def __init__(self):
        self.channels, self.timing, self.started, self.closed = [], None, False, False
        self.ai_channels = self
        self.timing = self
        self.in_stream = self
        FakeTask.instances.append(self)

    def add_ai_voltage_chan(self, name, min_val, max_val, terminal_config):
        self.channels.append((name, min_val, max_val))

    def cfg_samp_clk_timing(self, rate, sample_mode, samps_per_chan):
        self.clock = (rate, sample_mode)

    def start(self):
        self.started = True

    def stop(self):
        pass

    def close(self):
        self.closed = True


class FakeReader:
    """Stands in for AnalogMultiChannelReader: 1 kHz of known volts, paced like the device."""

    volts = np.array([0.0001, 0.0002, 0.00005, 0.0])
    fail_after: int | None = None

    def __init__(self, in_stream):
        self.reads = 0

    def read_many_sample(self, data, number_of_samples_per_channel, timeout):
        self.reads += 1
        if self.fail_after is not None and self.reads > self.fail_after:
            raise nidaqmx.errors.DaqReadError("device removed", -200279, 0)
        time.sleep(number_of_samples_per_channel / 1000.0)
        data[:, :number_of_samples_per_channel] = self.volts[:, None]
        return number_of_samples_per_channel


@pytest.fixture
def fake_daq(monkeypatch):
    FakeTask.instances.clear()
    FakeReader.fail_after = None
    monkeypatch.setattr(nidaqmx, "Task", FakeTask)
    monkeypatch.setattr(nidaqmx.stream_readers, "AnalogMultiChannelReader", FakeReader)


def test_configures_four_channels_and_converts_volts_to_newtons(fake_daq):
    config = Config()
    src = NidaqSource(config.acquisition.nidaq)
    src.start()
    pipe = make_pipeline(config, src)
    blocks = []
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        if (raw := src.read(0.1)) is not None:
            blocks.append(raw)
    src.close()
    task = FakeTask.instances[0]
    assert [c[0] for c in task.channels] == ["Dev1/ai1", "Dev1/ai2", "Dev1/ai3", "Dev1/ai4"]
    assert all(c[1:] == (-0.2, 0.2) for c in task.channels)
    assert task.clock[0] == 1000.0 and task.closed
    raw = RawBlock.concat(blocks)
    assert len(raw) >= 200
    assert np.all(np.diff(raw.t_device_s) == pytest.approx(0.001))
    force = pipe.process(raw)
    scales = np.array(config.acquisition.nidaq.scale_n_per_v)
    expected_cells = FakeReader.volts * scales  # 4.0 N, 8.3 N, 2.0 N, 0 N
    np.testing.assert_allclose(force.cells_n[-1], expected_cells)
    assert force.filtered_n[-1] == pytest.approx(expected_cells.sum())


def test_device_error_mid_run_is_reported_as_link_loss(fake_daq):
    FakeReader.fail_after = 3
    src = NidaqSource()
    src.start()
    time.sleep(0.5)
    events = src.events()
    src.close()
    lost = [e for e in events if e.state == LinkState.DISCONNECTED]
    assert lost and "device removed" in lost[0].message
