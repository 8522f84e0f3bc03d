"""The calibration wizard window: tare, known weights per cell, save the scales to the board.

Board commands wait for an ACK, so they run in a worker thread; captures collect raw samples
from the ForceFeed while the UI keeps painting. A source without commands (NI-DAQ) gets a
host-side tare and the scales are shown for the config file instead of being saved.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

from PySide6.QtCore import QTimer, Signal
from PySide6.QtWidgets import (
    QDialog,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
)

from robopatient.config import SignalConfig
from robopatient.errors import RobopatientError
from robopatient.signal.calibration import CellFit
from robopatient.ui.kiosk.calibration_steps import CELL_NAMES, CalibrationProcedure, CellFitError, StepKind
from robopatient.ui.kiosk.feed import ForceFeed, RawCapture

COMMAND_TIMEOUT_S = 5.0


def save_to_board(source, fits: list[CellFit]) -> None:
    """SET_SCALE per channel, SAVE_CAL, then GET_INFO so the host sees the new scales."""
    from robopatient.protocol import GetInfo, SaveCal, SetScale
    for ch, fit in enumerate(fits):
        source.command(SetScale, timeout=COMMAND_TIMEOUT_S, channel=ch, counts_per_n=float(fit.units_per_n))
    source.command(SaveCal, timeout=COMMAND_TIMEOUT_S)
    source.command(GetInfo, timeout=COMMAND_TIMEOUT_S)


class CalibrationWizard(QDialog):
    saved = Signal()  # the board now holds the new calibration (rebuild pipelines)

    def __init__(self, source, feed: ForceFeed, signal: SignalConfig, capture_s: float = 2.0,
                 pipeline=None, min_r2: float = 0.98, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Calibrate the plate")
        self.setMinimumSize(560, 460)
        self.source, self.feed, self.pipeline = source, feed, pipeline
        self.capture_s = capture_s
        self.tare_samples = max(1, min(1024, int(round(signal.tare_s * (source.status().rate_hz or 80.0)))))
        self.has_commands = hasattr(source, "command")
        self.proc = CalibrationProcedure(signal.calibration_weights_kg, signal.gravity_m_s2, min_r2=min_r2)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="calibration")
        self._job: Future | None = None
        self._job_done: Callable[[], None] | None = None
        self._capture: RawCapture | None = None
        self.fits: list[CellFit] = []

        self.step_label = QLabel()
        self.step_label.setWordWrap(True)
        self.instruction = QLabel()
        self.instruction.setWordWrap(True)
        self.progress = QProgressBar()
        self.progress.setRange(0, 100)
        self.action = QPushButton()
        self.back_button = QPushButton("Redo previous")
        self.message = QLabel()
        self.message.setWordWrap(True)
        self.table = QTableWidget(4, 4)
        self.table.setHorizontalHeaderLabels(["cell", "counts per N", "r²", "max residual N"])
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.setColumnWidth(0, 140)
        buttons = QHBoxLayout()
        buttons.addWidget(self.back_button)
        buttons.addStretch(1)
        buttons.addWidget(self.action)
        layout = QVBoxLayout(self)
        for w in (self.step_label, self.instruction, self.progress, self.message, self.table):
            layout.addWidget(w)
        layout.addLayout(buttons)
        self.action.clicked.connect(self._on_action)
        self.back_button.clicked.connect(self._on_back)
        self._timer = QTimer(self)
        self._timer.setInterval(50)
        self._timer.timeout.connect(self._poll)
        self._timer.start()
        self._refresh()

    # ------------------------------------------------------------------ steps

    def _refresh(self) -> None:
        step = self.proc.step
        n_capture = sum(1 for s in self.proc.steps if s.kind in (StepKind.REST, StepKind.WEIGHT))
        done = sum(1 for s in self.proc.steps[:self.proc.index] if s.kind in (StepKind.REST, StepKind.WEIGHT))
        self.step_label.setText(f"<b>Step {self.proc.index + 1} of {len(self.proc.steps)}</b>"
                                f" — {done} of {n_capture} readings")
        text = step.instruction()
        if step.kind is StepKind.REVIEW and not self.has_commands:
            text = "This source has no board to save to: copy the scales below into the config file."
        self.instruction.setText(text)
        self.action.setText({StepKind.TARE: "Tare", StepKind.REST: "Capture", StepKind.WEIGHT: "Capture",
                             StepKind.REVIEW: "Save to board" if self.has_commands else "Done",
                             StepKind.DONE: "Close"}[step.kind])
        busy = self._job is not None or self._capture is not None
        self.action.setEnabled(not busy)
        self.back_button.setEnabled(not busy and step.kind in (StepKind.WEIGHT, StepKind.REVIEW))

    def _on_action(self) -> None:
        step = self.proc.step
        self.message.setText("")
        if step.kind is StepKind.TARE:
            self._start_tare()
        elif step.kind in (StepKind.REST, StepKind.WEIGHT):
            self._capture = self.feed.start_capture()
            self.progress.setValue(0)
        elif step.kind is StepKind.REVIEW:
            if self.has_commands:
                self._run(lambda: save_to_board(self.source, self.fits), self._after_save)
            else:
                self._after_save()
        else:
            self.accept()
        self._refresh()

    def _on_back(self) -> None:
        self.proc.back()
        self._refresh()

    def _start_tare(self) -> None:
        if self.has_commands:
            from robopatient.protocol import GetInfo, Tare

            def tare() -> None:
                self.source.command(Tare, timeout=COMMAND_TIMEOUT_S + self.tare_samples / 10.0,
                                    n_samples=self.tare_samples)
                self.source.command(GetInfo, timeout=COMMAND_TIMEOUT_S)
            self._run(tare, self.proc.tared)
        else:
            if self.pipeline is not None:
                self.pipeline.start_tare()
            self.proc.tared()

    def _after_save(self) -> None:
        self.proc.saved()
        self.saved.emit()
        self.message.setText("Saved: the board now uses the new scales." if self.has_commands else "")

    def _run(self, fn, then) -> None:
        self._job, self._job_done = self._pool.submit(fn), then

    # ------------------------------------------------------------------ polling

    def _poll(self) -> None:
        if self._job is not None and self._job.done():
            job, then = self._job, self._job_done
            self._job = self._job_done = None
            exc = job.exception()
            if exc is not None:
                self.message.setText(f"<span style='color:#c0392b'>{exc}</span>")
            elif then is not None:
                then()
            self._refresh()
        if self._capture is not None:
            cap = self._capture
            self.progress.setValue(int(min(cap.duration_s / self.capture_s, 1.0) * 100))
            if cap.duration_s >= self.capture_s:
                self.feed.stop_capture(cap)
                self._capture = None
                try:
                    self.proc.record(cap.mean())
                    if self.proc.step.kind is StepKind.REVIEW:
                        self.fits = self.proc.fits()
                        self._show_fits()
                except RobopatientError as exc:  # a capture or fit the operator can redo
                    if isinstance(exc, CellFitError):  # a bad fit: redo that cell's weights
                        self.proc.redo_cell(exc.cell)
                    self.message.setText(f"<span style='color:#c0392b'>{exc}</span>")
                self._refresh()

    def _show_fits(self) -> None:
        for c, fit in enumerate(self.fits):
            for col, text in enumerate((f"{c + 1} {CELL_NAMES[c]}", f"{fit.units_per_n:.2f}", f"{fit.r2:.5f}",
                                        f"{fit.max_residual_n:.3f}")):
                self.table.setItem(c, col, QTableWidgetItem(text))

    def done(self, result: int) -> None:  # noqa: D401 (Qt name): also on reject/close
        if self._capture is not None:
            self.feed.stop_capture(self._capture)
            self._capture = None
        self._timer.stop()
        self._pool.shutdown(wait=False)
        super().done(result)
