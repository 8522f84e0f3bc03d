"""The trainee screen of the teaching kiosk: start, exam, "where does it hurt?", debrief.

Touch first: every target is a large painted button; the whole screen is painted in one
paintEvent under the participant window's transform (rotation, mirror, scale), and touches are
hit-tested through its inverse (PaintedScreen). It shows a `TraineeView` and emits what the
trainee did; the teaching controller and the flow (trainee_flow) decide what happens.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QPainter

from robopatient.config import UIConfig
from robopatient.face import Face
from robopatient.ui.abdomen_paint import MapGeometry, MapView, paint_map
from robopatient.ui.debrief_paint import Ink, paint_debrief
from robopatient.ui.face_frames import FaceFrames
from robopatient.ui.gauge_paint import Bands, paint_gauge
from robopatient.ui.painted import BACKGROUND, DIM, GREEN, RED, TEXT, PaintedScreen
from robopatient.ui.trainee_flow import Screen

BUTTON = QColor(52, 73, 94)
ACCENT = QColor(41, 128, 185)

LEVEL_TEXT = {"mild": "Ouch", "moderate": "That hurts!", "severe": "Aaah! Stop!"}


@dataclass(frozen=True)
class Layout:
    buttons: dict  # key -> (rect, label, colour, text px)
    map_shown: bool
    map_live: bool  # the map takes taps (answer) or presses (demo exam)


@dataclass(frozen=True)
class TraineeView:
    screen: Screen = Screen.START
    choices: tuple[tuple[str, str], ...] = ()  # start: (case name, title) buttons; empty: the instructor chose
    preset: str = ""  # start: what the instructor chose, as shown on the Start button ("" : a surprise)
    mode: str = "practice"  # practice | assessment
    case_title: str = ""  # "" while the case is hidden (surprise) or not chosen yet
    force_n: float = 0.0
    pain: float = 0.0  # 0..100, the face
    level: str | None = None  # the pain level last reached (mild, moderate, severe)
    examining: bool = False  # the exam clock runs (False: waiting for the first press)
    bands: Bands = Bands(5.0, 15.0, 40.0)
    map: MapView = field(default_factory=MapView)
    show_map: bool = True  # practice; assessment hides it
    surface: bool = False  # demo: the map is also the palpation surface
    debrief: dict | None = None
    banner: str = ""
    idle_left_s: float | None = None  # seconds until the screen goes back to the start


class TraineeWindow(PaintedScreen):
    chosen = Signal(str)  # start: a case name, or "" for "surprise me" / the instructor's preset
    done = Signal()
    answered = Signal(object)  # a region name, or None for "no tenderness"
    finished = Signal()  # debrief: the trainee is through
    touched = Signal()  # any touch (keeps the screen from going idle)
    surface = Signal(bool, float, float)  # demo: pressed / released at plate (x_mm, y_mm)
    painted = Signal(float)  # perf_counter() at the end of each paint (benchmark hook)

    def __init__(self, ui: UIConfig, abdomen, face: Face | None = None):
        super().__init__(ui)
        self.frames = FaceFrames(face)
        self.view = TraineeView()
        self.geo = MapGeometry(abdomen)  # where the map was last drawn (for hits)
        self.texts: list[str] = []  # what the last paint said
        self._pressing = False

    # ------------------------------------------------------------------ state

    def set_face(self, face: Face | None) -> None:
        self.frames.set_face(face)
        self.update()

    def show_view(self, view: TraineeView) -> None:
        self.view = view
        self.update()

    def prepare_frames(self, timeout: float = 30.0) -> None:
        _, lw, lh = self._transform()
        self.frames.set_side(self._face_px(self._face_rect(lw, lh, self.view)))
        self.frames.wait_ready(timeout)

    # ------------------------------------------------------------------ layout

    def _face_rect(self, lw: float, lh: float, v: TraineeView) -> QRectF:
        side = min(lh * 0.62, lw * 0.36)
        cx = lw * 0.60 if (v.show_map or v.surface) else lw * 0.45
        return QRectF(cx - side / 2, lh * 0.13, side, side)

    def _face_px(self, rect: QRectF) -> int:
        return max(int(round(rect.width() * self.ui.scale * self.devicePixelRatioF())), 1)

    def _layout(self, v: TraineeView, lw: float, lh: float) -> Layout:
        """Where the buttons and the map of a view go (logical coordinates): painting and
        hit-testing both use it, so a touch is judged against what the view shows."""
        buttons: dict[str, tuple[QRectF, str, QColor, float]] = {}
        map_bounds, live = None, False
        if v.screen == Screen.START:
            px = lh * 0.042
            if v.choices:
                items = list(v.choices) + [("", "Surprise me")]
                cols = 3 if len(items) > 4 else 2
                rows = (len(items) + cols - 1) // cols
                gap = lw * 0.02
                w = (lw * 0.9 - gap * (cols - 1)) / cols
                h = min(lh * 0.14, (lh * 0.62 - gap * (rows - 1)) / rows)
                for i, (name, title) in enumerate(items):
                    r, c = divmod(i, cols)
                    rect = QRectF(lw * 0.05 + c * (w + gap), lh * 0.32 + r * (h + gap), w, h)
                    buttons[f"case:{name}" if name else "surprise"] = (rect, title, BUTTON if name else ACCENT, px)
            else:
                buttons["start"] = (QRectF(lw * 0.3, lh * 0.5, lw * 0.4, lh * 0.18), "Start the exam", ACCENT,
                                    lh * 0.055)
        elif v.screen == Screen.EXAM:
            if v.show_map or v.surface:
                map_bounds, live = QRectF(lw * 0.03, lh * 0.12, lw * 0.34, lh * 0.70), v.surface
            buttons["done"] = (QRectF(lw * 0.62, lh * 0.86, lw * 0.34, lh * 0.11), "Done", GREEN.darker(140),
                               lh * 0.05)
        elif v.screen == Screen.ANSWER:
            map_bounds, live = QRectF(lw * 0.04, lh * 0.14, lw * 0.58, lh * 0.83), True
            buttons["none"] = (QRectF(lw * 0.66, lh * 0.42, lw * 0.31, lh * 0.16), "No tenderness", BUTTON,
                               lh * 0.045)
        elif v.screen == Screen.DEBRIEF:
            buttons["finish"] = (QRectF(lw * 0.66, lh * 0.87, lw * 0.30, lh * 0.11), "Finish", ACCENT, lh * 0.05)
        if map_bounds is not None:
            self.geo.fit(map_bounds)
        return Layout(buttons, map_bounds is not None, live)

    def _paint_buttons(self, ink: Ink, layout: Layout) -> None:
        p = ink.p
        for key, (rect, label, colour, px) in layout.buttons.items():
            p.setPen(Qt.NoPen)
            p.setBrush(colour)
            p.drawRoundedRect(rect, rect.height() * 0.18, rect.height() * 0.18)
            ink.text(rect.adjusted(8, 4, -8, -4), Qt.AlignCenter | Qt.TextWordWrap, label, TEXT,
                     self._font(f"btn{int(px)}", px, True))

    # ------------------------------------------------------------------ painting

    def paintEvent(self, event) -> None:  # noqa: N802 (Qt name)
        p = QPainter(self)
        p.fillRect(self.rect(), BACKGROUND)
        t, lw, lh = self._transform()
        self._fonts_for(lh)
        p.setTransform(t)
        p.setRenderHint(QPainter.Antialiasing, True)
        ink = Ink(p, self._font)
        v = self.view
        layout = self._layout(v, lw, lh)
        {Screen.START: self._paint_start, Screen.EXAM: self._paint_exam, Screen.ANSWER: self._paint_answer,
         Screen.DEBRIEF: self._paint_debrief}[v.screen](ink, lw, lh)
        self._paint_buttons(ink, layout)
        if v.banner:
            box = QRectF(0, 0, lw, lh * 0.07)
            p.fillRect(box, RED)
            ink.text(box, Qt.AlignCenter, v.banner, TEXT, self._font("banner", lh * 0.035, True))
        p.end()
        self.texts = ink.texts
        self.painted.emit(time.perf_counter())

    def _paint_start(self, ink: Ink, lw: float, lh: float) -> None:
        v = self.view
        ink.text(QRectF(0, lh * 0.05, lw, lh * 0.11), Qt.AlignCenter, "Abdominal examination", TEXT,
                 self._font("title", lh * 0.075, True))
        sub = ("Practice: the map shows where you have examined" if v.mode == "practice"
               else "Assessment: examine as you would a real patient")
        ink.text(QRectF(0, lh * 0.16, lw, lh * 0.06), Qt.AlignCenter, sub, DIM, self._font("sub", lh * 0.035))
        if v.choices:
            ink.text(QRectF(0, lh * 0.24, lw, lh * 0.06), Qt.AlignCenter, "Choose a patient", TEXT,
                     self._font("choose", lh * 0.04, True))
        else:
            what = v.preset or "a surprise patient"
            ink.text(QRectF(0, lh * 0.34, lw, lh * 0.08), Qt.AlignCenter, f"Your patient: {what}", TEXT,
                     self._font("preset", lh * 0.045))

    def _paint_exam(self, ink: Ink, lw: float, lh: float) -> None:
        v, p = self.view, ink.p
        head = v.case_title or ("Assessment" if v.mode == "assessment" else "Practice")
        ink.text(QRectF(lw * 0.03, lh * 0.015, lw * 0.94, lh * 0.08), Qt.AlignLeft | Qt.AlignVCenter,
                 head, DIM, self._font("head", lh * 0.04, True))
        if v.show_map or v.surface:
            # Assessment in the demo: the phantom outline only, as the surface to press on.
            paint_map(p, self.geo, v.map if v.show_map else MapView(regions=False))
            if v.surface:
                r = self.geo.rect
                ink.text(QRectF(r.left(), r.bottom() + lh * 0.01, r.width(), lh * 0.05), Qt.AlignCenter,
                         "Press and hold here to palpate", DIM, self._font("hint", lh * 0.03))
        face = self._face_rect(lw, lh, v)
        self.frames.set_side(self._face_px(face))
        img = self.frames.image(v.pain)
        if img is not None:
            k = self.ui.scale * self.devicePixelRatioF()
            w, h = img.width() / k, img.height() / k
            p.drawImage(QRectF(face.center().x() - w / 2, face.center().y() - h / 2, w, h), img)
        bar_w = max(lw * 0.045, 18.0)
        bar = QRectF(lw * 0.91 - bar_w / 2, lh * 0.12, bar_w, lh * 0.66)
        ink.texts.extend(paint_gauge(p, bar, v.bands, v.force_n, lh * 0.026))
        ink.text(QRectF(bar.left() - lw * 0.05, bar.bottom() + lh * 0.01, bar.width() + lw * 0.1, lh * 0.05),
                 Qt.AlignCenter, f"{v.force_n:.0f} N", TEXT, self._font("force", lh * 0.035, True))
        prompt = LEVEL_TEXT.get(v.level or "", "") if v.pain > 5 else ""
        if not prompt:
            prompt = "Examine the abdomen" if v.examining else "Begin when you are ready"
        ink.text(QRectF(face.left() - lw * 0.1, face.bottom() + lh * 0.01, face.width() + lw * 0.2, lh * 0.09),
                 Qt.AlignCenter, prompt, RED if v.pain > 5 else TEXT, self._font("prompt", lh * 0.055, True))

    def _paint_answer(self, ink: Ink, lw: float, lh: float) -> None:
        v = self.view
        ink.text(QRectF(0, lh * 0.02, lw, lh * 0.1), Qt.AlignCenter, "Where does it hurt?", TEXT,
                 self._font("title", lh * 0.075, True))
        paint_map(ink.p, self.geo, MapView(regions=True, labels=True, selected=v.map.selected),
                  self._font("region", lh * 0.028, True))
        ink.text(QRectF(lw * 0.66, lh * 0.2, lw * 0.31, lh * 0.16), Qt.AlignCenter | Qt.TextWordWrap,
                 "Tap the region the patient showed you", DIM, self._font("hint2", lh * 0.034))

    def _paint_debrief(self, ink: Ink, lw: float, lh: float) -> None:
        v = self.view
        if v.debrief is not None:
            paint_debrief(ink.p, ink, QRectF(0, lh * 0.02, lw, lh * 0.84), v.debrief, self.geo)
        else:
            ink.text(QRectF(0, lh * 0.4, lw, lh * 0.1), Qt.AlignCenter, "Preparing your debrief...", TEXT,
                     self._font("title", lh * 0.05, True))
        if v.idle_left_s is not None:
            ink.text(QRectF(lw * 0.03, lh * 0.88, lw * 0.5, lh * 0.08), Qt.AlignLeft | Qt.AlignVCenter,
                     f"Back to the start in {max(int(v.idle_left_s), 0)} s", DIM, self._font("idle", lh * 0.03))

    def _closing(self) -> None:
        self.frames.close()

    # ------------------------------------------------------------------ input

    def _current(self) -> Layout:
        _, lw, lh = self._transform()
        return self._layout(self.view, lw, lh)

    def button_at(self, pos) -> str | None:
        q = self._logical(pos)
        return next((key for key, b in self._current().buttons.items() if b[0].contains(q)), None)

    def region_at(self, pos) -> str | None:
        """The region under a window position on the map of the current view (None: off the map)."""
        return self.geo.region_at(self._logical(pos)) if self._current().map_shown else None

    def centre_of(self, key: str) -> QPointF:
        """Window position of a button's centre, or of a region's ("region:NAME") (tests, scripts)."""
        t, _, _ = self._transform()
        layout = self._current()
        if key.startswith("region:"):
            return t.map(self.geo.box(key.split(":", 1)[1]).center())
        return t.map(layout.buttons[key][0].center())

    def map_point(self, u: float, v: float) -> QPointF:
        """Window position of body coordinates (u, v) on the map of the current view (tests)."""
        self._current()
        t, _, _ = self._transform()
        return t.map(self.geo.point(u, v))

    def mousePressEvent(self, event) -> None:  # noqa: N802
        self.touched.emit()
        pos = event.position()
        key = self.button_at(pos)
        layout = self._current()
        screen = self.view.screen
        if key in ("surprise", "start"):
            self.chosen.emit("")
        elif key and key.startswith("case:"):
            self.chosen.emit(key.split(":", 1)[1])
        elif key == "done":
            self.done.emit()
        elif key == "none":
            self.answered.emit(None)
        elif key == "finish":
            self.finished.emit()
        elif layout.map_live and screen == Screen.ANSWER:
            region = self.region_at(pos)
            if region is not None:
                self.answered.emit(region)
        elif layout.map_live and screen == Screen.EXAM:
            self._press_at(pos)

    def _press_at(self, pos) -> None:
        xy = self.geo.plate_at(self._logical(pos))
        if xy is None:
            self._release()
            return
        self._pressing = True
        self.surface.emit(True, xy[0], xy[1])

    def _release(self) -> None:
        if self._pressing:
            self._pressing = False
            self.surface.emit(False, float("nan"), float("nan"))

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        if self._pressing:
            self.touched.emit()
            self._press_at(event.position())

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        self._release()
