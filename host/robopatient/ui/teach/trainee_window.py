"""The trainee screen of the teaching kiosk: start, exam, "where does it hurt?", debrief.

Touch first: every target is a large painted button; the whole screen is painted in one
paintEvent under the participant window's transform (rotation, mirror, scale), and touches are
hit-tested through its inverse (PaintedScreen). It shows a `TraineeView` and emits what the
trainee did; the teaching controller and the flow (flow) decide what happens.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QPainter

from robopatient.config import UIConfig
from robopatient.face import Face
from robopatient.teaching.conclusion import Conclusion
from robopatient.ui.kiosk.face_frames import FaceFrames
from robopatient.ui.kiosk.painted import BACKGROUND, DIM, GREEN, RED, TEXT, PaintedScreen
from robopatient.ui.teach.abdomen_paint import MapGeometry, MapView, paint_map
from robopatient.ui.teach.debrief_paint import Ink, paint_debrief
from robopatient.ui.teach.flow import Screen
from robopatient.ui.teach.gauge_paint import Bands, paint_gauge

BUTTON = QColor(52, 73, 94)
ACCENT = QColor(41, 128, 185)

LEVEL_TEXT = {"mild": "Ouch", "moderate": "That hurts!", "severe": "Aaah! Stop!"}


@dataclass(frozen=True)
class Layout:
    """Where everything of one view goes, in logical coordinates (landscape or portrait)."""

    u: float  # the text unit: fonts are fractions of it (the short side, as seen in landscape)
    boxes: dict  # name -> QRectF (face, bar, map bounds, texts)
    buttons: dict  # key -> (rect, label, colour, text px)
    map_shown: bool
    map_live: bool  # the map takes taps (answer) or presses (demo exam)


# Rects as fractions (x, y, w, h) of the logical width and height: (landscape, portrait). Portrait
# is the back-projection of the reference set-up (rotation -90): the face above, the map below.
EXAM_BOXES = {
    "head": ((0.03, 0.015, 0.94, 0.08), (0.04, 0.01, 0.92, 0.05)),
    "map": ((0.03, 0.12, 0.34, 0.70), (0.04, 0.50, 0.72, 0.34)),
    "bar": ((0.887, 0.12, 0.045, 0.66), (0.85, 0.08, 0.07, 0.72)),
    "done": ((0.62, 0.86, 0.34, 0.11), (0.55, 0.885, 0.41, 0.09)),
    # asking the patient: where does it hurt, breathe in (Murphy's sign), cough (cough tenderness)
    "ask": ((0.03, 0.86, 0.18, 0.11), (0.03, 0.885, 0.16, 0.09)),
    "inspire": ((0.23, 0.86, 0.18, 0.11), (0.20, 0.885, 0.16, 0.09)),
    "cough": ((0.43, 0.86, 0.16, 0.11), (0.37, 0.885, 0.16, 0.09)),
}
PATIENT_REQUESTS = {"ask": "Ask: where does it hurt?", "inspire": "Breathe in", "cough": "Cough, please"}
ANSWER_BOXES = {
    "title": ((0.0, 0.02, 1.0, 0.10), (0.0, 0.01, 1.0, 0.07)),
    "map": ((0.04, 0.14, 0.58, 0.83), (0.04, 0.09, 0.92, 0.52)),
    "hint": ((0.66, 0.13, 0.31, 0.10), (0.05, 0.615, 0.90, 0.045)),
    "none": ((0.66, 0.25, 0.15, 0.11), (0.05, 0.665, 0.44, 0.07)),
    "generalised": ((0.82, 0.25, 0.15, 0.11), (0.51, 0.665, 0.44, 0.07)),
    "signs_title": ((0.66, 0.38, 0.31, 0.05), (0.05, 0.74, 0.90, 0.035)),
    "signs": ((0.66, 0.43, 0.31, 0.30), (0.05, 0.775, 0.90, 0.11)),
    "confirm": ((0.66, 0.80, 0.31, 0.13), (0.15, 0.895, 0.70, 0.085)),
}
SIGN_LABELS = {"rebound": "Rebound", "rovsing": "Rovsing's", "murphy": "Murphy's", "cough": "Cough",
               "percussion": "Percussion", "guarding": "Guarding"}
DEBRIEF_BOXES = {
    "body": ((0.0, 0.02, 1.0, 0.84), (0.0, 0.01, 1.0, 0.87)),
    "idle": ((0.03, 0.88, 0.50, 0.08), (0.03, 0.93, 0.45, 0.05)),
    "finish": ((0.66, 0.87, 0.30, 0.11), (0.52, 0.895, 0.44, 0.09)),
}


def _rects(table: dict, portrait: bool, lw: float, lh: float) -> dict[str, QRectF]:
    return {k: QRectF(f[portrait][0] * lw, f[portrait][1] * lh, f[portrait][2] * lw, f[portrait][3] * lh)
            for k, f in table.items()}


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
    progress: str = ""  # debrief: one line comparing this exam with the trainee's earlier ones
    banner: str = ""
    idle_left_s: float | None = None  # seconds until the screen goes back to the start
    history: str = ""  # exam: the case's history ("" hidden: assessment, or the case has none)
    caption: str = ""  # exam: what the patient just did or said (shown a few seconds)


class TraineeWindow(PaintedScreen):
    chosen = Signal(str)  # start: a case name, or "" for "surprise me" / the instructor's preset
    done = Signal()
    request = Signal(str)  # exam: the trainee asks the patient: ask (where does it hurt?), inspire, cough
    answered = Signal(object)  # the conclusion (teaching.conclusion.Conclusion)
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
        self.request_keys: dict[str, str] = {"ask": "A", "inspire": "B", "cough": "C"}  # the controller's config
        self.picked: set[str] = set()  # the answer screen: the regions tapped, and the signs
        self.signs: set[str] = set()

    # ------------------------------------------------------------------ state

    def set_face(self, face: Face | None) -> None:
        self.frames.set_face(face)
        self.update()

    def show_view(self, view: TraineeView) -> None:
        if view.screen == Screen.ANSWER and self.view.screen != Screen.ANSWER:
            self.picked, self.signs = set(), set()  # a new answer
        self.view = view
        self.update()

    def prepare_frames(self, timeout: float = 30.0) -> None:
        """Wait until every face level is ready at the exam screen's size (screenshots, benchmarks)."""
        _, lw, lh = self._transform()
        exam = dataclasses.replace(self.view, screen=Screen.EXAM)
        self.frames.set_side(self._face_px(self._layout(exam, lw, lh).boxes["face"]))
        self.frames.wait_ready(timeout)
        self._layout(self.view, lw, lh)  # the map placement of the view shown

    # ------------------------------------------------------------------ layout

    def _face_px(self, rect: QRectF) -> int:
        return max(int(round(rect.width() * self.ui.scale * self.devicePixelRatioF())), 1)

    def _layout(self, v: TraineeView, lw: float, lh: float) -> Layout:
        """Where the buttons, the map and the texts of a view go (logical coordinates): painting
        and hit-testing both use it, so a touch is judged against what the view shows."""
        portrait = lw < lh
        u = min(lh, lw * 0.625)
        boxes: dict[str, QRectF] = {}
        buttons: dict[str, tuple[QRectF, str, QColor, float]] = {}
        live = False
        if v.screen == Screen.START:
            if v.choices:
                items = list(v.choices) + [("", "Surprise me")]
                cols = 2 if portrait or len(items) <= 4 else 3
                rows = (len(items) + cols - 1) // cols
                gap = lw * 0.02
                top, room = (lh * 0.22, lh * 0.72) if portrait else (lh * 0.32, lh * 0.62)
                w = (lw * 0.9 - gap * (cols - 1)) / cols
                h = min(u * 0.14, (room - gap * (rows - 1)) / rows)
                for i, (name, title) in enumerate(items):
                    r, c = divmod(i, cols)
                    rect = QRectF(lw * 0.05 + c * (w + gap), top + r * (h + gap), w, h)
                    buttons[f"case:{name}" if name else "surprise"] = (rect, title, BUTTON if name else ACCENT,
                                                                      u * 0.042)
            else:
                buttons["start"] = (QRectF(lw / 2 - u * 0.32, lh * 0.5, u * 0.64, u * 0.18), "Start the exam", ACCENT,
                                    u * 0.055)
        elif v.screen == Screen.EXAM:
            boxes = _rects(EXAM_BOXES, portrait, lw, lh)
            with_map = v.show_map or v.surface
            side = min(lw * 0.62, lh * 0.34) if portrait else min(lh * 0.62, lw * 0.36)
            cx = lw * 0.42 if portrait else (lw * 0.60 if with_map else lw * 0.45)
            boxes["face"] = face = QRectF(cx - side / 2, lh * 0.07 if portrait else lh * 0.13, side, side)
            boxes["prompt"] = QRectF(face.left() - u * 0.15, face.bottom() + u * 0.01, face.width() + u * 0.3, u * 0.09)
            if not with_map:
                del boxes["map"]
            live = with_map and v.surface
            buttons["done"] = (boxes.pop("done"), "Done", GREEN.darker(140), u * 0.05)
            for key, label in PATIENT_REQUESTS.items():
                buttons[key] = (boxes.pop(key), label, BUTTON, u * 0.034)
            boxes["caption"] = QRectF(face.left() - u * 0.3, boxes["prompt"].bottom(), face.width() + u * 0.6,
                                      u * 0.11)
        elif v.screen == Screen.ANSWER:
            boxes = _rects(ANSWER_BOXES, portrait, lw, lh)
            live = True
            buttons["none"] = (boxes.pop("none"), "No tenderness", BUTTON, u * 0.032)
            buttons["generalised"] = (boxes.pop("generalised"), "Generalised tenderness", BUTTON, u * 0.032)
            area = boxes.pop("signs")
            cols = 3 if portrait else 2
            rows = (len(SIGN_LABELS) + cols - 1) // cols
            gap = u * 0.012
            w, h = (area.width() - gap * (cols - 1)) / cols, (area.height() - gap * (rows - 1)) / rows
            for i, (sign, label) in enumerate(SIGN_LABELS.items()):
                r, c = divmod(i, cols)
                rect = QRectF(area.left() + c * (w + gap), area.top() + r * (h + gap), w, h)
                buttons[f"sign:{sign}"] = (rect, label, ACCENT if sign in self.signs else BUTTON, u * 0.03)
            ready = bool(self.picked)
            buttons["confirm"] = (boxes.pop("confirm"), "Confirm: tender where marked" if ready else
                                  "Tap the tender region(s)", GREEN.darker(140) if ready else BUTTON.darker(130),
                                  u * 0.038)
        elif v.screen == Screen.DEBRIEF:
            boxes = _rects(DEBRIEF_BOXES, portrait, lw, lh)
            buttons["finish"] = (boxes.pop("finish"), "Finish", ACCENT, u * 0.05)
        if "map" in boxes:
            self.geo.fit(boxes["map"])
        return Layout(u, boxes, buttons, "map" in boxes, live)

    def _paint_buttons(self, ink: Ink, layout: Layout) -> None:
        p = ink.painter()
        for key, (rect, label, colour, px) in layout.buttons.items():
            p.setPen(Qt.PenStyle.NoPen)
            p.setBrush(colour)
            p.drawRoundedRect(rect, rect.height() * 0.18, rect.height() * 0.18)
            ink.text(rect.adjusted(8, 4, -8, -4), Qt.AlignmentFlag.AlignCenter | Qt.TextFlag.TextWordWrap, label, TEXT,
                     self._font(f"btn{int(px)}", px, True))

    # ------------------------------------------------------------------ painting

    def paintEvent(self, event) -> None:  # noqa: N802 (Qt name)
        p = QPainter(self)
        p.fillRect(self.rect(), BACKGROUND)
        t, lw, lh = self._transform()
        self._fonts_for(lh)
        p.setTransform(t)
        p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        ink = Ink(p, self._font)
        v = self.view
        layout = self._layout(v, lw, lh)
        {Screen.START: self._paint_start, Screen.EXAM: self._paint_exam, Screen.ANSWER: self._paint_answer,
         Screen.DEBRIEF: self._paint_debrief}[v.screen](ink, layout, lw, lh)
        self._paint_buttons(ink, layout)
        if v.banner:
            box = QRectF(0, 0, lw, layout.u * 0.07)
            p.fillRect(box, RED)
            ink.text(box, Qt.AlignmentFlag.AlignCenter, v.banner, TEXT, self._font("banner", layout.u * 0.035, True))
        p.end()
        self.texts = ink.texts
        self.painted.emit(time.perf_counter())

    def _paint_start(self, ink: Ink, layout: Layout, lw: float, lh: float) -> None:
        v, u = self.view, layout.u
        top = lh * 0.03 if lw < lh else lh * 0.05
        ink.text(QRectF(0, top, lw, u * 0.11), Qt.AlignmentFlag.AlignCenter, "Abdominal examination", TEXT,
                 self._font("title", u * 0.075, True))
        sub = ("Practice: the map shows where you have examined" if v.mode == "practice"
               else "Assessment: examine as you would a real patient")
        ink.text(QRectF(0, top + u * 0.11, lw, u * 0.06), Qt.AlignmentFlag.AlignCenter | Qt.TextFlag.TextWordWrap,
                 sub, DIM,
                 self._font("sub", u * 0.035))
        if v.choices:
            ink.text(QRectF(0, top + u * 0.19, lw, u * 0.06), Qt.AlignmentFlag.AlignCenter, "Choose a patient", TEXT,
                     self._font("choose", u * 0.04, True))
        else:
            what = v.preset or "a surprise patient"
            ink.text(QRectF(0, lh * 0.5 - u * 0.16, lw, u * 0.08), Qt.AlignmentFlag.AlignCenter,
                     f"Your patient: {what}", TEXT,
                     self._font("preset", u * 0.045))

    def _paint_exam(self, ink: Ink, layout: Layout, lw: float, lh: float) -> None:
        v, p, u, box = self.view, ink.painter(), layout.u, layout.boxes
        head = v.case_title or ("Assessment" if v.mode == "assessment" else "Practice")
        if v.history:
            head = f"{head} - {v.history}"
        ink.text(box["head"], Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter | Qt.TextFlag.TextWordWrap,
                 head, DIM, self._font("head", u * 0.034, True))
        if layout.map_shown:
            # Assessment in the demo: the phantom outline only, as the surface to press on.
            paint_map(p, self.geo, dataclasses.replace(v.map, labels=True, orient=True) if v.show_map
                      else MapView(regions=False), self._font("exam-region", u * 0.022, False))
            if v.surface:
                r = self.geo.rect
                ink.text(QRectF(r.left(), r.bottom() + u * 0.01, r.width(), u * 0.05), Qt.AlignmentFlag.AlignCenter,
                         "Press and hold here to palpate", DIM, self._font("hint", u * 0.03))
        face = box["face"]
        self.frames.set_side(self._face_px(face))
        img = self.frames.image(v.pain)
        if img is not None:
            k = self.ui.scale * self.devicePixelRatioF()
            w, h = img.width() / k, img.height() / k
            p.drawImage(QRectF(face.center().x() - w / 2, face.center().y() - h / 2, w, h), img)
        bar = box["bar"]
        ink.texts.extend(paint_gauge(p, bar, v.bands, v.force_n, u * 0.026))
        ink.text(QRectF(bar.center().x() - u * 0.1, bar.bottom() + u * 0.01, u * 0.2, u * 0.05),
                 Qt.AlignmentFlag.AlignCenter, f"{v.force_n:.0f} N", TEXT, self._font("force", u * 0.035, True))
        prompt = LEVEL_TEXT.get(v.level or "", "") if v.pain > 5 else ""  # what the patient says
        said = bool(prompt)
        if not said:
            prompt = "Examine the abdomen" if v.examining else "Begin when you are ready"
        ink.text(box["prompt"], Qt.AlignmentFlag.AlignCenter, prompt, RED if said else TEXT,
                 self._font("prompt", u * 0.055, True))
        if v.caption:
            ink.text(box["caption"], Qt.AlignmentFlag.AlignCenter | Qt.TextFlag.TextWordWrap, v.caption, TEXT,
                     self._font("caption", u * 0.034))

    def _paint_answer(self, ink: Ink, layout: Layout, lw: float, lh: float) -> None:
        u, box = layout.u, layout.boxes
        ink.text(box["title"], Qt.AlignmentFlag.AlignCenter, "Where did you find the abdomen tender?", TEXT,
                 self._font("title", u * 0.06, True))
        paint_map(ink.painter(), self.geo, MapView(regions=True, labels=True, selected=frozenset(self.picked),
                                                   orient=True),
                  self._font("region", u * 0.028, True))
        ink.text(box["hint"], Qt.AlignmentFlag.AlignCenter | Qt.TextFlag.TextWordWrap,
                 "Tap each tender region, or say there is no "
                 "tenderness, or that it is generalised", DIM, self._font("hint2", u * 0.03))
        ink.text(box["signs_title"], Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter,
                 "Signs you elicited (tap to mark):", DIM,
                 self._font("hint3", u * 0.028))

    def _paint_debrief(self, ink: Ink, layout: Layout, lw: float, lh: float) -> None:
        v, u, box = self.view, layout.u, layout.boxes
        if v.debrief is not None:
            body = box["body"]
            if v.progress:  # one line under the debrief, taken from its bottom
                line_h = lh * 0.045
                body = QRectF(body.x(), body.y(), body.width(), body.height() - line_h)
                ink.text(QRectF(body.x() + lw * 0.03, body.bottom(), body.width() - lw * 0.06, line_h),
                         Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, v.progress, TEXT,
                         self._font("progress", u * 0.032, True))
            paint_debrief(ink.painter(), ink, body, v.debrief, self.geo)
        else:
            ink.text(box["body"], Qt.AlignmentFlag.AlignCenter, "Preparing your debrief...", TEXT,
                     self._font("waiting", u * 0.05, True))
        if v.idle_left_s is not None:
            ink.text(box["idle"], Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter,
                     f"Back to the start in {max(int(v.idle_left_s), 0)} s", DIM, self._font("idle", u * 0.03))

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

    def keyPressEvent(self, event) -> None:  # noqa: N802 (Qt name)
        """The exam screen's keys for asking the patient (teaching.key_ask, key_inspire, key_cough)."""
        text = event.text().upper()
        for request, key in self.request_keys.items():
            if text and text == key.upper() and self.view.screen == Screen.EXAM:
                self.touched.emit()
                self.request.emit(request)
                return
        super().keyPressEvent(event)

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
        elif key in PATIENT_REQUESTS:
            self.request.emit(key)
        elif key in ("none", "generalised"):
            self.answered.emit(Conclusion.parse(key, sorted(self.signs)))
        elif key and key.startswith("sign:"):
            self.signs ^= {key.split(":", 1)[1]}
            self.update()
        elif key == "confirm":
            if self.picked:
                self.answered.emit(Conclusion.parse(sorted(self.picked), sorted(self.signs)))
        elif key == "finish":
            self.finished.emit()
        elif layout.map_live and screen == Screen.ANSWER:
            region = self.region_at(pos)
            if region is not None:
                self.picked ^= {region}
                self.update()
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
