"""The instructor console: the operator window of the teaching kiosk.

Set up the next exam (case or the trainee's choice or a hidden surprise; practice or assessment;
optional trainee id), watch the live hand over the map and the pain, read today's exams, open
any past debrief (a debrief.json, drawn exactly as the trainee saw it) and export the table to
CSV. Like the study console it only shows what it is given and emits requests; operator
commands stay on the configured chords.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import pyqtgraph as pg
from PySide6.QtCore import QRectF, Qt, Signal
from PySide6.QtGui import QFont, QPainter
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QPushButton,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from robopatient import files
from robopatient.config import Config
from robopatient.errors import InputError, RobopatientError
from robopatient.records.trainee_index import TraineeIndex
from robopatient.teaching.exam_log import load_debrief
from robopatient.ui.kiosk.console import ConsoleWindow
from robopatient.ui.kiosk.feed import FeedWindow
from robopatient.ui.kiosk.painted import BACKGROUND, FontCache
from robopatient.ui.teach.abdomen_paint import MapGeometry, MapView, paint_map
from robopatient.ui.teach.debrief_paint import Ink, case_title, paint_debrief, score_text
from robopatient.ui.teach.gauge_paint import Bands
from robopatient.ui.teach.trainee_page import TraineePage

CHOOSE = ""  # the trainee chooses the case on the start screen
SURPRISE = "*"  # a random case, its name hidden until the debrief
EXAM_COLUMNS = ("time", "trainee", "case", "mode", "verdict", "score", "answer", "light", "deep", "max N",
                "above limit", "pain events", "duration")


@dataclass(frozen=True)
class ExamRow:
    """One finished exam in the instructor's table (and the CSV)."""

    folder: str
    started: str  # local time text, e.g. "2026-12-15 10:41"
    trainee: str
    case: str
    mode: str
    score: str
    light: int
    deep: int
    duration_s: float
    verdict: str = ""  # pass, fail; "" for an older debrief
    correct: bool | None = None  # the conclusion
    max_force_n: float | None = None
    above_limit_s: float | None = None
    pain_events: int | None = None

    def cells(self) -> tuple[str, ...]:
        t = self.started[11:16] if len(self.started) >= 16 else self.started
        return (t, self.trainee, self.case, self.mode, self.verdict.upper() or "-", self.score,
                "-" if self.correct is None else ("right" if self.correct else "wrong"), f"{self.light}/9",
                f"{self.deep}/9", "-" if self.max_force_n is None else f"{self.max_force_n:.0f}",
                "-" if self.above_limit_s is None else f"{self.above_limit_s:.1f} s",
                "-" if self.pain_events is None else str(self.pain_events),
                f"{int(self.duration_s // 60)}:{int(round(self.duration_s % 60)):02d}")


def exam_row(folder: str | Path, debrief: dict, started: str = "", trainee: str = "", mode: str = "") -> ExamRow:
    cov = debrief.get("coverage") or {}
    return ExamRow(str(folder), started or str(debrief.get("finished", "")).replace("T", " "),
                   trainee or str(debrief.get("trainee", "")), case_title(debrief),
                   mode or str(debrief.get("mode", "")), score_text(debrief.get("score")),
                   len(cov.get("light") or ()), len(cov.get("deep") or ()), float(debrief.get("duration_s") or 0.0),
                   str(debrief.get("verdict") or ""), (debrief.get("answer") or {}).get("correct"),
                   _num(debrief.get("max_force_n")), _num(debrief.get("time_above_limit_s")),
                   len(debrief["pain_events"]) if isinstance(debrief.get("pain_events"), list) else None)


def _num(x) -> float | None:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else None


def write_exams_csv(path: str | Path, rows: list[ExamRow]) -> None:
    """The table as CSV: one row per exam, full start time, seconds, the folder for reference."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(("started", "trainee", "case", "mode", "score", "light_regions", "deep_regions",
                "duration_s", "folder", "verdict", "answer_correct", "max_force_n", "time_above_limit_s",
                "pain_events"))
    for r in rows:  # an id like =HYPERLINK(...) is shown as text by a spreadsheet, never run
        w.writerow([files.csv_cell(v) for v in (
            r.started, r.trainee, r.case, r.mode, r.score, r.light, r.deep, f"{r.duration_s:.1f}", r.folder,
            r.verdict, "" if r.correct is None else r.correct, "" if r.max_force_n is None else r.max_force_n,
            "" if r.above_limit_s is None else r.above_limit_s, "" if r.pain_events is None else r.pain_events)])
    files.save(path, buf.getvalue().encode("utf-8"))  # atomic: an earlier export stays whole on a full disk


class MapWidget(QWidget):
    """The abdomen map in a widget (the console's live view)."""

    def __init__(self, abdomen) -> None:
        super().__init__()
        self.geo = MapGeometry(abdomen)
        self.view = MapView()
        self.setMinimumSize(220, 220)

    def show_map(self, view: MapView) -> None:
        if view != self.view:
            self.view = view
            self.update()

    def paintEvent(self, event) -> None:  # noqa: N802 (Qt name)
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        p.fillRect(self.rect(), BACKGROUND)
        self.geo.fit(QRectF(self.rect()).adjusted(8, 8, -8, -8))
        paint_map(p, self.geo, self.view, self.font())
        p.end()


class DebriefWidget(QWidget):
    """A debrief dict drawn as on the trainee's screen."""

    def __init__(self, abdomen, debrief: dict) -> None:
        super().__init__()
        self.geo = MapGeometry(abdomen)
        self.debrief = debrief
        self.texts: list[str] = []
        self._font = FontCache()
        self.setMinimumSize(900, 560)

    def paintEvent(self, event) -> None:  # noqa: N802
        self._font.follow(self.height())
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        p.fillRect(self.rect(), BACKGROUND)
        ink = Ink(p, self._font)
        paint_debrief(p, ink, QRectF(self.rect()).adjusted(6, 6, -6, -6), self.debrief, self.geo)
        p.end()
        self.texts = ink.texts


class DebriefDialog(QDialog):
    def __init__(self, abdomen, debrief: dict, title: str, parent=None) -> None:
        super().__init__(parent)
        self.setWindowTitle(f"Debrief - {title}")
        self.view = DebriefWidget(abdomen, debrief)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.view)
        self.resize(1200, 720)


def read_debrief(path: str | Path) -> dict:
    """The debrief of an exam folder (or its debrief.json); a RobopatientError naming the file when unusable."""
    p = Path(path)
    if p.is_file() and p.name != "debrief.json":
        raise InputError(p, "not an exam's debrief.json")
    folder = p if p.is_dir() else p.parent
    data = load_debrief(folder)
    if not isinstance(data, dict) or "coverage" not in data:
        raise InputError(folder / "debrief.json", "not a debrief (no 'coverage')")
    return data


class InstructorConsole(ConsoleWindow):
    bands_requested = Signal(list)  # exam folders: force bands from an examiner's exams (teach calibrate)

    def __init__(self, config: Config, abdomen, cases: list[tuple[str, str]], bands: Bands) -> None:
        super().__init__("Robopatient - instructor", config, "waiting for a trainee")
        self.abdomen = abdomen
        self.bands = bands
        self.rows: list[ExamRow] = []
        self.dialogs: list[QDialog] = []
        self.data_dir = Path(config.teaching.data_dir)  # the controller's data folder (trainee pages)

        # ---- next exam
        self.trainee = QLineEdit()
        self.trainee.setPlaceholderText("optional, e.g. student number")
        self.case = QComboBox()
        self.case.addItem("trainee chooses", CHOOSE)
        self.case.addItem("surprise (hidden random case)", SURPRISE)
        for name, title in cases:
            self.case.addItem(title, name)
        self.mode = QComboBox()
        self.mode.addItem("practice (map shown)", "practice")
        self.mode.addItem("assessment (map hidden)", "assessment")
        # Off: a practice exam does not give the diagnosis away; the trainee finds it by examining.
        self.known = QCheckBox("Known case (practice: show the diagnosis)")
        self.known.setChecked(config.teaching.known_case)
        self.mode.currentIndexChanged.connect(
            lambda _i: self.known.setEnabled(self.mode.currentData() == "practice"))
        setup = QGroupBox("Next exam")
        sv = QVBoxLayout(setup)
        form = QFormLayout()
        form.addRow("Trainee", self.trainee)
        form.addRow("Case", self.case)
        form.addRow("Mode", self.mode)
        form.addRow("", self.known)
        sv.addLayout(form)
        self.abort_button = QPushButton("Abort exam")
        self.abort_button.clicked.connect(self.abort_requested)
        self.calibrate_button = QPushButton("Calibrate plate...")
        self.calibrate_button.clicked.connect(self.calibrate_requested)
        sv.addWidget(self.abort_button)
        sv.addWidget(self.calibrate_button)
        # Word-wrapped labels in their own box: inside a form's group they get a wrong height.
        now = QGroupBox("Now")
        nv = QVBoxLayout(now)
        nv.addWidget(self.state_label)
        nv.addWidget(self.message)
        self.message.setMinimumHeight(48)
        left = QWidget()
        lv = QVBoxLayout(left)
        lv.addWidget(setup)
        lv.addWidget(now)
        lv.addWidget(self.device)
        lv.addStretch(1)
        left.setMaximumWidth(360)

        # ---- live: map, pain, force
        self.map = MapWidget(abdomen)
        self.pain_label = QLabel("Pain -")
        big = QFont()
        big.setPointSize(16)
        big.setBold(True)
        self.pain_label.setFont(big)
        pg.setConfigOptions(antialias=False, background="w", foreground="k")
        self.force_plot = pg.PlotWidget(title="Force")
        self.force_plot.setLabel("left", "N")
        self.force_plot.setLabel("bottom", "s")
        self.force_plot.setYRange(0, bands.full_scale_n, padding=0)
        self.force_curve = self.force_plot.plot(pen=pg.mkPen("k", width=2))
        for value, colour in ((bands.light_max_n, "#27ae60"), (bands.deep_min_n, "#2980b9"),
                              (bands.safe_limit_n, "#c0392b")):
            self.force_plot.addItem(pg.InfiniteLine(value, angle=0, pen=pg.mkPen(colour, width=2,
                                                                                 style=Qt.PenStyle.DashLine)))
        centre = QWidget()
        cv = QVBoxLayout(centre)
        cv.addWidget(QLabel("Live: hand position and regions covered"))
        cv.addWidget(self.map, 3)
        cv.addWidget(self.pain_label)
        cv.addWidget(self.force_plot, 2)

        # ---- today's exams
        self.table = QTableWidget(0, len(EXAM_COLUMNS))
        self.table.setHorizontalHeaderLabels(EXAM_COLUMNS)
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        self.table.setSelectionBehavior(QTableWidget.SelectionBehavior.SelectRows)
        self.table.cellDoubleClicked.connect(lambda r, _c: self.open_row(r))
        open_button = QPushButton("Open debrief")
        open_button.clicked.connect(lambda: self.open_row(self.table.currentRow()))
        file_button = QPushButton("Open file...")
        file_button.clicked.connect(self._browse_debrief)
        export_button = QPushButton("Export CSV...")
        export_button.clicked.connect(self._browse_export)
        trainee_button = QPushButton("Trainee's progress...")
        trainee_button.clicked.connect(self._trainee_of_selection)
        self.bands_button = QPushButton("Bands from selected exams")
        self.bands_button.setToolTip("Force bands from an experienced examiner's exams on this phantom: a light "
                                     "pass, a deep pass, then one press as hard as they would ever press")
        self.bands_button.clicked.connect(lambda: self.bands_requested.emit(self.selected_folders()))
        buttons = QHBoxLayout()
        for b in (open_button, file_button, export_button, trainee_button, self.bands_button):
            buttons.addWidget(b)
        right = QWidget()
        rv = QVBoxLayout(right)
        rv.addWidget(QLabel("Today's exams"))
        rv.addWidget(self.table, 1)
        rv.addLayout(buttons)

        split = QSplitter(Qt.Orientation.Horizontal)
        split.addWidget(left)
        split.addWidget(centre)
        split.addWidget(right)
        split.setSizes([320, 560, 620])
        self.setCentralWidget(split)
        ui = config.ui
        self.show_shortcuts(
            f"Shortcuts: abort exam {ui.shortcut_abort}, quit {ui.shortcut_quit}, "
            f"this window {ui.shortcut_operator}")

    # ------------------------------------------------------------------ requests

    def _before_close(self) -> None:
        for d in self.dialogs:
            d.close()

    def add_case(self, name: str, title: str) -> None:
        if self.case.findData(name) < 0:
            self.case.addItem(title, name)

    def next_exam(self) -> tuple[str, str, str]:
        """(trainee id, case choice: CHOOSE | SURPRISE | a case name, mode)."""
        return self.trainee.text().strip(), self.case.currentData(), self.mode.currentData()

    def known_case(self) -> bool:
        """The next exam names its case to the trainee: a practice exam with "known case" ticked."""
        return self.known.isChecked() and self.mode.currentData() == "practice"

    def set_next_exam(self, case: str | None = None, mode: str | None = None, trainee: str | None = None,
                      known_case: bool | None = None) -> bool:
        """Preset the next exam (command line); False if the case or mode is not offered."""
        ok = True
        if case is not None:
            i = self.case.findData(case)
            ok = i >= 0 and ok
            if i >= 0:
                self.case.setCurrentIndex(i)
        if mode is not None:
            i = self.mode.findData(mode)
            ok = i >= 0 and ok
            if i >= 0:
                self.mode.setCurrentIndex(i)
        if trainee is not None:
            self.trainee.setText(trainee)
        if known_case is not None:
            self.known.setChecked(known_case)
        return ok

    def _browse_debrief(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Debrief", "", "Debrief (debrief.json);;JSON (*.json)")
        if path:
            self.open_debrief(path)

    def _browse_export(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export today's exams", "exams.csv", "CSV (*.csv)")
        if path:
            self.export_csv(path)

    # ------------------------------------------------------------------ actions

    def open_row(self, row: int) -> DebriefDialog | None:
        if not 0 <= row < len(self.rows):
            self.show_message("Select an exam in the table first.", error=True)
            return None
        return self.open_debrief(self.rows[row].folder)

    def open_debrief(self, path: str | Path) -> DebriefDialog | None:
        try:
            debrief = read_debrief(path)
        except RobopatientError as exc:
            self.show_message(str(exc), error=True)
            return None
        dialog = DebriefDialog(self.abdomen, debrief, case_title(debrief) or str(path), self)
        self.dialogs.append(dialog)
        dialog.show()
        return dialog

    def selected_folders(self) -> list[str]:
        """The exam folders of the selected rows, in the order they were recorded."""
        rows = sorted({i.row() for i in self.table.selectedIndexes()})
        return [self.rows[r].folder for r in rows if 0 <= r < len(self.rows)]

    def _trainee_of_selection(self) -> None:
        row = self.table.currentRow()
        who = self.rows[row].trainee if 0 <= row < len(self.rows) else self.trainee.text().strip()
        if not who:
            self.show_message("Select an exam of the trainee, or type the trainee id under Next exam.", error=True)
            return
        self.open_trainee(who)

    def open_trainee(self, trainee: str) -> TraineePage | None:
        """The trainee's page: score over time, recurring misses, every past debrief a double click away."""
        try:
            with TraineeIndex(self.data_dir) as index:
                index.update()
                found = index.history(trainee)
        except OSError as exc:
            self.show_message(f"cannot read the exams in {self.data_dir}: {exc}", error=True)
            return None
        if not found:
            self.show_message(f"No exams of trainee {trainee!r} in {self.data_dir}.", error=True)
            return None
        page = TraineePage(found[0], self.data_dir, self.open_debrief, self)
        self.dialogs.append(page)
        page.show()
        return page

    def export_csv(self, path: str | Path) -> bool:
        try:
            write_exams_csv(path, self.rows)
        except RobopatientError as exc:  # the atomic writer's refusal, which names the file and the cause
            self.show_message(str(exc), error=True)
            return False
        self.show_message(f"Exported {len(self.rows)} exams to {path}")
        return True

    # ------------------------------------------------------------------ display

    def set_running(self, running: bool) -> None:
        self.abort_button.setEnabled(running)
        self.calibrate_button.setEnabled(not running)
        self.bands_button.setEnabled(not running)

    def show_live(self, view: MapView, pain: float | None, level: str | None) -> None:
        self.map.show_map(view)
        if pain is None or not math.isfinite(pain):
            self.pain_label.setText("Pain -")
        else:
            self.pain_label.setText(f"Pain {pain:.0f} / 100" + (f" ({level})" if level else ""))

    def show_plot(self, window: FeedWindow) -> None:
        if len(window.t_device_s):
            self.force_curve.setData(window.t_device_s - window.t_device_s[-1], window.filtered_n)
            self.force_plot.setXRange(-self.config.ui.plot_window_s, 0, padding=0)

    def set_exams(self, rows: list[ExamRow]) -> None:
        self.rows = []
        self.table.setRowCount(0)
        for r in rows:
            self.add_exam(r)

    def add_exam(self, row: ExamRow) -> None:
        if any(r.folder == row.folder for r in self.rows):
            return
        self.rows.append(row)
        i = self.table.rowCount()
        self.table.insertRow(i)
        for col, text in enumerate(row.cells()):
            self.table.setItem(i, col, QTableWidgetItem(text))
        self.table.scrollToBottom()
