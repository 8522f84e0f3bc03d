"""The operator console: session set-up and control, live force, trials, device status, agent.

It only shows what it is given (`show_*`, `add_trial`) and emits requests (signals); the
kiosk controller decides. Plots are pyqtgraph; everything updates at a few Hz except the force
plot, and nothing here touches the source, the engine or the agent directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor, QFont, QFontMetrics
from PySide6.QtWidgets import (
    QComboBox,
    QFileDialog,
    QFormLayout,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QPlainTextEdit,
    QPushButton,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from robopatient.analysis.measures import cumulative_agree  # no scipy: fast kiosk start
from robopatient.answers import Answer
from robopatient.config import Config
from robopatient.ui.kiosk.console import ConsoleWindow
from robopatient.ui.kiosk.feed import FeedWindow
from robopatient.ui.study.view import MappingLine

CELL_COLOURS = ("#e67e22", "#3498db", "#9b59b6", "#1abc9c")
TABLE_COLUMNS = ("#", "voice", "phase", "trial", "target N", "track", "amp", "pitch", "reached",
                 "answer", "latency s")
# The widest text of each column (voices come from the config): the widths are set once from
# these, because ResizeToContents re-measures every row on each insert (tens of ms late in a session).
TABLE_SAMPLES = ("999", "", "practice", "120", "20", "3", "0.037", "1.30", "yes", "disagree (invalid)", "9.99")


@dataclass(frozen=True)
class ConsoleRow:
    """One finished trial as the console shows it."""

    seq: int
    voice: str
    phase: str  # "main" | "familiarisation"
    trial: int
    target_n: float
    track: int
    amplitude: float
    pitch: float
    reached: bool
    answer: Answer | None  # None: not asked (the force never reached the target)
    reaction_s: float = math.nan
    valid: bool = True

    def cells(self) -> tuple[str, ...]:
        answer = "-" if self.answer is None else self.answer.value
        return (str(self.seq), self.voice, "practice" if self.phase == "familiarisation" else "main",
                str(self.trial), f"{self.target_n:g}", str(self.track), f"{self.amplitude:.3f}",
                f"{self.pitch:.2f}", "yes" if self.reached else "no",
                answer if self.valid else f"{answer} (invalid)",
                "" if math.isnan(self.reaction_s) else f"{self.reaction_s:.2f}")


class PolicyHeatmaps(pg.GraphicsLayoutWidget):
    """P(play) over amplitude x pitch, one small heatmap per target force."""

    def __init__(self, forces: list[float], amplitudes: list[float], pitches: list[float]):
        super().__init__()
        self.setBackground("w")
        self.images: list[pg.ImageItem] = []
        self._last: np.ndarray | None = None
        cmap = pg.colormap.get("viridis")
        amp_ticks = [[(i, f"{20 * math.log10(a):.0f}") for i, a in enumerate(amplitudes)]]
        pitch_ticks = [[(i, f"{p:g}") for i, p in enumerate(pitches)]]
        for k, f in enumerate(forces):
            plot = self.addPlot(row=0, col=k, title=f"{f:g} N")
            img = pg.ImageItem(np.zeros((len(amplitudes), len(pitches))))
            img.setColorMap(cmap)
            img.setLevels((0.0, 1.0))
            plot.addItem(img)
            plot.getAxis("bottom").setTicks([[(i + 0.5, t) for i, t in amp_ticks[0]]])
            plot.getAxis("left").setTicks([[(i + 0.5, t) for i, t in pitch_ticks[0]]])
            plot.setLabel("bottom", "amp dB")
            if k == 0:
                plot.setLabel("left", "pitch")
            plot.setMouseEnabled(False, False)
            plot.hideButtons()
            self.images.append(img)

    def show_policy(self, policy) -> bool:
        """policy[force][amplitude][pitch]; True if the picture changed."""
        if policy is None:
            return False
        table = np.asarray(policy, dtype=float)
        if self._last is not None and self._last.shape == table.shape and np.array_equal(self._last, table):
            return False
        self._last = table.copy()
        # Scale to the largest probability but at least twice uniform, so a uniform policy
        # shows as one mid colour, not as "everything at the maximum".
        n = table[0].size if table.ndim == 3 and table.size else 1
        top = max(float(table.max()) if table.size else 0.0, 2.0 / n)
        for img, t in zip(self.images, table):
            img.setImage(t, levels=(0.0, top))
        return True


class OperatorWindow(ConsoleWindow):
    start_requested = Signal(str, str, str)  # participant id, first voice ("" = counterbalanced), config path
    pause_requested = Signal()
    resume_requested = Signal()

    def __init__(self, config: Config):
        super().__init__("Robopatient - operator", config, "idle")
        s = config.session
        self._choices: dict[str, list[Answer | None]] = {}
        self._plot_target: float | None = None

        # ---- set-up and control
        self.participant = QLineEdit()
        self.participant.setPlaceholderText("e.g. P7")
        self.first_voice = QComboBox()
        self.first_voice.addItem("counterbalanced", "")
        for v in s.voices:
            self.first_voice.addItem(v, v)
        self.config_path = QLineEdit()
        self.config_path.setPlaceholderText("defaults (study numbers)")
        browse = QPushButton("...")
        browse.setMaximumWidth(32)
        browse.clicked.connect(self._browse)
        cfg_row = QHBoxLayout()
        cfg_row.addWidget(self.config_path)
        cfg_row.addWidget(browse)
        self.start_button = QPushButton("Start")
        self.pause_button = QPushButton("Pause")
        self.resume_button = QPushButton("Resume")
        self.abort_button = QPushButton("Abort")
        self.calibrate_button = QPushButton("Calibrate plate...")
        self.start_button.clicked.connect(self._start)
        self.pause_button.clicked.connect(self.pause_requested)
        self.resume_button.clicked.connect(self.resume_requested)
        self.abort_button.clicked.connect(self.abort_requested)
        self.calibrate_button.clicked.connect(self.calibrate_requested)
        # Word-wrapped labels go below the forms: in a QFormLayout row they get a wrong height.
        setup = QGroupBox("Session")
        sv = QVBoxLayout(setup)
        form = QFormLayout()
        form.addRow("Participant", self.participant)
        form.addRow("First voice", self.first_voice)
        form.addRow("Config file", cfg_row)
        sv.addLayout(form)
        buttons = QGridLayout()
        for i, b in enumerate((self.start_button, self.pause_button, self.resume_button, self.abort_button)):
            buttons.addWidget(b, i // 2, i % 2)
        sv.addLayout(buttons)
        sv.addWidget(self.calibrate_button)
        sv.addWidget(self.state_label)
        sv.addWidget(self.message)

        # ---- device status
        device = self.device
        self.status_labels = device.labels

        left = QWidget()
        lv = QVBoxLayout(left)
        lv.addWidget(setup)
        lv.addWidget(device)
        lv.addStretch(1)
        left.setMaximumWidth(360)

        # ---- live force plot and learning curve
        pg.setConfigOptions(antialias=False, background="w", foreground="k")
        self.force_plot = pg.PlotWidget(title="Force")
        self.force_plot.setLabel("left", "N")
        self.force_plot.setLabel("bottom", "s")
        self.force_plot.addLegend(offset=(5, 5))
        self._y_floor = self._y_top = max(s.targets_n) * 1.25
        self.force_plot.setYRange(0, self._y_top, padding=0)
        self.cell_curves = [self.force_plot.plot(pen=pg.mkPen(c, width=1), name=f"cell {i + 1}")
                            for i, c in enumerate(CELL_COLOURS)]
        self.total_curve = self.force_plot.plot(pen=pg.mkPen("k", width=2), name="total")
        self.target_line = pg.InfiniteLine(angle=0, pen=pg.mkPen("#c0392b", width=2, style=Qt.PenStyle.DashLine))
        self.target_line.setVisible(False)
        self.force_plot.addItem(self.target_line)
        self.curve_plot = pg.PlotWidget(title="Learning curve: cumulative P(Agree), main trials")
        self.curve_plot.setYRange(0, 1)
        self.curve_plot.setLabel("bottom", "trial")
        self.curve_plot.addLegend(offset=(5, 5))
        self.learning_curves: dict[str, pg.PlotDataItem] = {}
        centre = QSplitter(Qt.Orientation.Vertical)
        centre.addWidget(self.force_plot)
        centre.addWidget(self.curve_plot)

        # ---- trials, policy, mapping
        self.table = QTableWidget(0, len(TABLE_COLUMNS))
        self.table.setHorizontalHeaderLabels(TABLE_COLUMNS)
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Interactive)
        self.table.horizontalHeader().setStretchLastSection(True)
        metrics = QFontMetrics(self.table.font())
        for col, (head, sample) in enumerate(zip(TABLE_COLUMNS, TABLE_SAMPLES)):
            texts = [head, sample] + (list(s.voices) if col == 1 else [])
            self.table.setColumnWidth(col, max(metrics.horizontalAdvance(t) for t in texts) + 16)
        self.table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        self.table.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        learning = config.learning
        self.heatmaps = PolicyHeatmaps(s.targets_n, learning.amplitudes, learning.pitches)
        self.heatmaps.setMinimumHeight(150)
        self.policy_label = QLabel("Agent policy: P(play) per target force")
        self.mapping_text = QPlainTextEdit()
        self.mapping_text.setReadOnly(True)
        self.mapping_text.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.mapping_text.setPlaceholderText("The learned force-to-sound mapping appears here at the end "
                                             "or when the stop rule is met.")
        mono = QFont("DejaVu Sans Mono")
        self.mapping_text.setFont(mono)
        self.mapping_text.setMaximumHeight(140)
        right = QWidget()
        rv = QVBoxLayout(right)
        rv.addWidget(QLabel("Trials"))
        rv.addWidget(self.table, 3)
        rv.addWidget(self.policy_label)
        rv.addWidget(self.heatmaps, 2)
        rv.addWidget(QLabel("Learned mapping"))
        rv.addWidget(self.mapping_text)

        split = QSplitter(Qt.Orientation.Horizontal)
        split.addWidget(left)
        split.addWidget(centre)
        split.addWidget(right)
        split.setStretchFactor(1, 3)
        split.setStretchFactor(2, 3)
        self.setCentralWidget(split)
        ui = config.ui
        self.show_shortcuts(
            f"Shortcuts: pause {ui.shortcut_pause}, resume {ui.shortcut_resume}, abort {ui.shortcut_abort}, "
            f"quit {ui.shortcut_quit}; answers {', '.join(f'{k} = {v}' for k, v in s.answer_keys.items())}")
        self.set_running(False)

    # ------------------------------------------------------------------ requests

    def _browse(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Session config", "", "TOML (*.toml);;All files (*)")
        if path:
            self.config_path.setText(path)

    def _start(self) -> None:
        self.start_requested.emit(self.participant.text().strip(), self.first_voice.currentData() or "",
                                  self.config_path.text().strip())

    # ------------------------------------------------------------------ display

    def set_running(self, running: bool, paused: bool = False) -> None:
        for w in (self.participant, self.first_voice, self.config_path, self.start_button, self.calibrate_button):
            w.setEnabled(not running)
        self.pause_button.setEnabled(running and not paused)
        self.resume_button.setEnabled(running and paused)
        self.abort_button.setEnabled(running)

    def show_plot(self, window: FeedWindow, target_n: float | None) -> None:
        if len(window.t_device_s):
            t = window.t_device_s - window.t_device_s[-1]
            for i, curve in enumerate(self.cell_curves):
                curve.setData(t, window.cells_n[:, i])
            self.total_curve.setData(t, window.filtered_n)
            self.force_plot.setXRange(-self.config.ui.plot_window_s, 0, padding=0)
            # Room for the largest target at least; presses far past it stay visible.
            top = max(self._y_floor, float(window.filtered_n.max()) * 1.1)
            if abs(top - self._y_top) > 0.5:
                self._y_top = top
                self.force_plot.setYRange(0, top, padding=0)
        if target_n != self._plot_target:
            self._plot_target = target_n
            self.target_line.setVisible(target_n is not None)
            if target_n is not None:
                self.target_line.setValue(target_n)

    def show_policy(self, policy) -> None:
        self.heatmaps.show_policy(policy)

    def show_mapping(self, rows: tuple[MappingLine, ...] | list, title: str = "") -> None:
        lines = [title] if title else []
        lines.append(f"{'voice':<8} {'force N':>8} {'amp dB':>7} {'pitch':>6} {'P(Agree)':>9}")
        for r in rows:
            db = 20 * math.log10(r.amplitude) if r.amplitude > 0 else -math.inf
            pa = "-" if math.isnan(r.p_agree) else f"{r.p_agree:.2f}"
            lines.append(f"{r.voice:<8} {r.force_n:8.1f} {db:7.1f} {r.pitch:6.2f} {pa:>9}")
        self.mapping_text.setPlainText("\n".join(lines))

    def clear_session(self) -> None:
        self.table.setRowCount(0)
        self._choices.clear()
        for c in self.learning_curves.values():
            c.setData([], [])
        self.mapping_text.clear()

    def add_trial(self, row: ConsoleRow) -> None:
        r = self.table.rowCount()
        self.table.insertRow(r)
        for col, text in enumerate(row.cells()):
            item = QTableWidgetItem(text)
            if col == 9 and row.valid:
                item.setForeground(QColor("#27ae60" if row.answer == Answer.AGREE else
                                          "#c0392b" if row.answer == Answer.DISAGREE else "#7f8c8d"))
            self.table.setItem(r, col, item)
        self.table.scrollToBottom()
        if row.phase == "main" and row.valid:
            choices = self._choices.setdefault(row.voice, [])
            choices.append(row.answer)
            curve = self.learning_curves.get(row.voice)
            if curve is None:
                colour = ("#2980b9", "#c0392b", "#16a085", "#8e44ad")[len(self.learning_curves) % 4]
                curve = self.curve_plot.plot(pen=pg.mkPen(colour, width=2), name=row.voice)
                self.learning_curves[row.voice] = curve
            y = cumulative_agree(choices)
            curve.setData(np.arange(1, len(y) + 1), y)
