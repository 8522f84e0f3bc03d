"""The instructor's page of one trainee: score over time, the items missed again and again, and
every past exam, whose debrief opens with a double click (from the trainee index)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import pyqtgraph as pg
from PySide6.QtWidgets import (
    QDialog,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
)

from robopatient.records.trainee_index import TraineeHistory

COLUMNS = ("Date", "Case", "Verdict", "Score", "Missed")
VERDICT_COLOURS = {"pass": "#27ae60", "fail": "#c0392b", None: "#7f8c8d"}


class TraineePage(QDialog):
    def __init__(self, history: TraineeHistory, data_dir: str | Path, open_debrief: Callable[[Path], object],
                 parent=None) -> None:
        super().__init__(parent)
        self.history = history
        self.data_dir = Path(data_dir)
        self._open = open_debrief
        d = history.to_dict()
        self.setWindowTitle(f"Trainee {history.trainee}")
        mean = f", mean score {d['mean_score']:.0f}" if d["mean_score"] is not None else ""
        self.summary = QLabel(f"<b>{history.trainee}</b>: {len(history.exams)} exams, {d['finished']} finished, "
                              f"{d['passed']} passed{mean}")
        self.plot = pg.PlotWidget(title="Score over time")
        self.plot.setLabel("left", "score")
        self.plot.setLabel("bottom", "exam")
        self.plot.setYRange(0, 100, padding=0.05)
        scored = [(i + 1, e) for i, e in enumerate(history.exams) if e.score is not None]
        self.points = [(n, float(e.score)) for n, e in scored if e.score is not None]
        if self.points:
            xs, ys = zip(*self.points)
            self.plot.plot(list(xs), list(ys), pen=pg.mkPen("k", width=2))
            self.plot.plot(list(xs), list(ys), pen=None, symbol="o", symbolSize=9,
                           symbolBrush=[VERDICT_COLOURS.get(e.verdict, "#7f8c8d") for _, e in scored])
        recurring = "; ".join(f"{m.detail} ({n} of {len(history.exams)}){' - critical' if m.critical else ''}"
                              for m, n in history.recurring)
        self.recurring = QLabel("Missed again and again: " + (recurring or "nothing yet"))
        self.recurring.setWordWrap(True)
        self.table = QTableWidget(len(history.exams), len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        self.table.setSelectionBehavior(QTableWidget.SelectionBehavior.SelectRows)
        for i, e in enumerate(history.exams):
            cells = (e.created[:16].replace("T", " "), e.case_title or e.case,
                     e.verdict or ("?" if e.status == "finished" else e.status),
                     f"{e.score:.0f}" if e.score is not None else "-", ", ".join(m.detail for m in e.missed))
            for col, text in enumerate(cells):
                self.table.setItem(i, col, QTableWidgetItem(text))
        self.table.cellDoubleClicked.connect(lambda r, _c: self.open_exam(r))
        open_button = QPushButton("Open debrief")
        open_button.clicked.connect(lambda: self.open_exam(self.table.currentRow()))
        layout = QVBoxLayout(self)
        layout.addWidget(self.summary)
        layout.addWidget(self.plot, 2)
        layout.addWidget(self.recurring)
        layout.addWidget(self.table, 2)
        layout.addWidget(open_button)
        self.resize(760, 720)

    def open_exam(self, row: int) -> object:
        if not 0 <= row < len(self.history.exams):
            return None
        return self._open(self.data_dir / self.history.exams[row].folder)
