"""The calibration wizard against the board emulator: tare, weights per cell, save to the board."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from PySide6.QtCore import Qt

from robopatient.config import Config, EmulatorConfig, SignalConfig
from robopatient.signal import make_pipeline
from robopatient.sources import open_source
from robopatient.sources.emulator.profiles import LiveProfile
from robopatient.ui.kiosk.calibration import CalibrationWizard
from robopatient.ui.kiosk.calibration_steps import CalibrationProcedure, CellFitError, StepKind
from robopatient.ui.kiosk.feed import ForceFeed, IdleReader

G = 9.80665


@pytest.fixture
def plate():
    cfg = Config()
    emu = EmulatorConfig(rate_hz=1000.0, noise_n=0.05)
    cfg = dataclasses.replace(cfg, acquisition=dataclasses.replace(cfg.acquisition, emulator=emu))
    live = LiveProfile(rise_tau_s=0.01, fall_tau_s=0.01)
    source = open_source(cfg, "emulator", profile=live)
    source.start()
    feed = ForceFeed()
    reader = IdleReader(source, make_pipeline(cfg, source), feed).start()
    yield source, live, feed, emu
    reader.stop()
    source.close()


def _put(live, cell: int | None, kg: float) -> None:
    w = np.zeros(4)
    if cell is not None:
        w[cell] = 1.0
    live.set_weights(w if cell is not None else np.full(4, 0.25))
    live.set_force(kg * G if cell is not None else 0.0)


def _press(qtbot, wizard, expected_next: StepKind | None = None) -> None:
    before = wizard.proc.index
    qtbot.mouseClick(wizard.action, Qt.LeftButton)
    qtbot.waitUntil(lambda: wizard.proc.index != before or "color:#c0392b" in wizard.message.text(),
                    timeout=10_000)


def test_wizard_fits_every_cell_and_saves_to_the_board(qtbot, plate, screenshots):
    source, live, feed, emu = plate
    signal = SignalConfig(tare_s=0.05)
    wizard = CalibrationWizard(source, feed, signal, capture_s=0.12)
    qtbot.addWidget(wizard)
    wizard.show()
    saved = []
    wizard.saved.connect(lambda: saved.append(True))
    assert wizard.proc.step.kind is StepKind.TARE
    _put(live, None, 0)
    _press(qtbot, wizard)  # tare on the board (TARE command, then GET_INFO)
    assert wizard.proc.step.kind is StepKind.REST
    _press(qtbot, wizard)
    for cell in range(4):
        for kg in signal.calibration_weights_kg:
            assert wizard.proc.step.cell == cell and wizard.proc.step.weight_kg == kg
            assert f"{kg:g} kg on cell {cell + 1}" in wizard.instruction.text()
            _put(live, cell, kg)
            qtbot.wait(60)  # the weight settles
            _press(qtbot, wizard)
    _put(live, None, 0)
    assert wizard.proc.step.kind is StepKind.REVIEW, wizard.message.text()
    fitted = [f.units_per_n for f in wizard.fits]
    assert fitted == pytest.approx(emu.counts_per_n, rel=0.01)
    assert all(f.r2 > 0.999 for f in wizard.fits)
    assert wizard.table.item(0, 1).text() == f"{fitted[0]:.2f}"
    wizard.grab().save(str(screenshots / "calibration-review.png"))
    _press(qtbot, wizard)  # save: SET_SCALE x4, SAVE_CAL, GET_INFO
    assert wizard.proc.step.kind is StepKind.DONE and saved == [True]
    assert source.model.eeprom["scales"] == pytest.approx(fitted)
    assert list(source.status().info["scales"]) == pytest.approx(fitted, rel=1e-5)


def test_a_missing_weight_is_refused_and_that_cell_redone(qtbot, plate):
    source, live, feed, _ = plate
    wizard = CalibrationWizard(source, feed, SignalConfig(tare_s=0.05), capture_s=0.1)
    qtbot.addWidget(wizard)
    _put(live, None, 0)
    _press(qtbot, wizard)
    _press(qtbot, wizard)
    for cell in range(4):
        for kg in (0.5, 1.0, 1.5):
            _put(live, cell if cell != 2 else None, kg)  # nothing was put on cell 3
            qtbot.wait(40)
            _press(qtbot, wizard)
    assert "cell 3 (back-right)" in wizard.message.text() and "redo" in wizard.message.text()
    assert wizard.proc.step.kind is StepKind.WEIGHT and wizard.proc.step.cell == 2
    assert wizard.fits == []  # nothing to save


def test_a_failed_save_is_reported_and_can_be_retried(qtbot, plate):
    source, live, feed, _ = plate
    wizard = CalibrationWizard(source, feed, SignalConfig(tare_s=0.05), capture_s=0.1)
    qtbot.addWidget(wizard)
    proc = wizard.proc
    proc.tared()
    proc.record(np.zeros(4))
    for cell in range(4):
        for kg in proc.weights_kg:
            v = np.zeros(4)
            v[cell] = 2000.0 * kg * G
            proc.record(v)
    wizard.fits = proc.fits()
    wizard._refresh()
    source.emulator.unplug(30.0)  # the cable comes out
    qtbot.waitUntil(lambda: source.status().state.value != "connected", timeout=5000)
    _press(qtbot, wizard)
    assert "color:#c0392b" in wizard.message.text()
    assert proc.step.kind is StepKind.REVIEW  # nothing lost: the fits are still there to save


def test_procedure_order_and_bad_captures():
    proc = CalibrationProcedure([0.5, 1.0, 1.5])
    kinds = [s.kind for s in proc.steps]
    assert kinds[:2] == [StepKind.TARE, StepKind.REST] and kinds.count(StepKind.WEIGHT) == 12
    with pytest.raises(ValueError, match="nothing to capture in the tare step"):
        proc.record(np.zeros(4))
    proc.tared()
    with pytest.raises(ValueError, match="4 finite readings"):
        proc.record(np.array([1.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="4 finite readings"):
        proc.record(np.zeros(3))
    proc.record(np.zeros(4))
    for _ in range(12):
        proc.record(np.full(4, 7.0))  # readings that never change with the weight
    with pytest.raises(CellFitError) as err:
        proc.fits()
    assert err.value.cell == 0
    with pytest.raises(ValueError, match="must be positive"):
        CalibrationProcedure([0.5, -1.0])
