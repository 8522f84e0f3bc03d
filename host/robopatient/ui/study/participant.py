"""The participant window: the pain face, the force bar with the target marker, the prompts.

Painted by hand in one paintEvent (no child widgets), so the whole screen can be rotated,
mirrored and scaled for back-projection with one transform, and a frame costs a few ms.
The touch buttons are painted too and hit-tested through the inverse transform.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QImage, QPainter, QPen

from robopatient.answers import Answer
from robopatient.config import FaceConfig, UIConfig
from robopatient.face import Face, follow, intensity_from_force
from robopatient.ui.kiosk.face_frames import FaceFrames
from robopatient.ui.kiosk.painted import BACKGROUND, DIM, GREEN, RED, TEXT, PaintedScreen
from robopatient.ui.study.view import ParticipantView


class ParticipantWindow(PaintedScreen):
    """Shows a ParticipantView; `answered(key)` when a touch button is pressed."""

    answered = Signal(str)  # the answer key, e.g. "1"
    pressed = Signal(bool)  # demo: mouse held down over the face (True) / released (False)
    painted = Signal(float)  # perf_counter() at the end of each paint (benchmark hook)

    def __init__(self, ui: UIConfig, face_config: FaceConfig, face: Face | None = None,
                 answer_keys: Mapping[str, str] | None = None, full_scale_n: float = 20.0,
                 clock: Callable[[], float] = time.monotonic):
        super().__init__(ui)
        self.face_config = face_config
        self.full_scale_n = ui.bar_full_scale_n or full_scale_n
        keys = answer_keys or {"1": "agree", "0": "disagree"}
        self.agree_key = next((k for k, v in keys.items() if v == "agree"), "1")
        self.disagree_key = next((k for k, v in keys.items() if v == "disagree"), "0")
        self.frames = FaceFrames(face)
        self.view = ParticipantView()
        self.intensity = 0.0  # displayed (smoothed) intensity
        self._clock = clock
        self._t_last: float | None = None
        self._buttons: dict[str, QRectF] = {}

    # ------------------------------------------------------------------ state

    def set_face(self, face: Face | None) -> None:
        self.frames.set_face(face)
        self.update()

    def show_view(self, view: ParticipantView) -> None:
        """Take a new view and advance the face intensity one display step toward its force."""
        now = self._clock()
        dt = 0.0 if self._t_last is None else now - self._t_last
        self._t_last = now
        target = intensity_from_force(view.force_n, self.face_config.intensity_per_n,
                                      self.face_config.max_intensity)
        self.intensity = follow(self.intensity, target, dt, self.face_config.smoothing_s)
        self.view = view
        self.update()

    def set_intensity_now(self, intensity: float) -> None:
        """Jump the displayed intensity (no smoothing): for screenshots and tests."""
        self.intensity = float(intensity)
        self.update()

    # ------------------------------------------------------------------ geometry

    def _layout(self, lw: float, lh: float) -> dict[str, QRectF]:
        side = min(lh * 0.64, lw * 0.62)
        face = QRectF(lw * 0.44 - side / 2, lh * 0.09, side, side)
        bar_w = max(lw * 0.045, 18.0)
        bar = QRectF(lw * 0.86 - bar_w / 2, lh * 0.12, bar_w, face.bottom() - lh * 0.12)
        return {"face": face, "bar": bar,
                "prompt": QRectF(0, lh * 0.74, lw, lh * 0.10),
                "detail": QRectF(0, lh * 0.835, lw, lh * 0.05),
                "agree": QRectF(lw * 0.08, lh * 0.89, lw * 0.30, lh * 0.09),
                "disagree": QRectF(lw * 0.62, lh * 0.89, lw * 0.30, lh * 0.09),
                "counter": QRectF(lw * 0.02, lh * 0.01, lw * 0.5, lh * 0.06),
                "banner": QRectF(0, 0, lw, lh * 0.07)}

    # ------------------------------------------------------------------ painting

    def paintEvent(self, event) -> None:  # noqa: N802 (Qt name)
        p = QPainter(self)
        p.fillRect(self.rect(), BACKGROUND)
        t, lw, lh = self._transform()
        self._fonts_for(lh)
        p.setTransform(t)
        p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        box = self._layout(lw, lh)
        v = self.view
        if v.state == "end" and v.mapping:
            self._paint_mapping(p, box["face"], lw, lh)
        else:
            self._paint_face(p, box["face"])
            self._paint_bar(p, box["bar"], lh)
        self._paint_texts(p, box, lh)
        self._buttons = {}
        if v.accepts_answer and self.ui.show_touch_buttons:
            self._paint_buttons(p, box, lh)
        if v.banner:
            p.fillRect(box["banner"], RED)
            p.setPen(TEXT)
            p.setFont(self._font("banner", lh * 0.035, True))
            p.drawText(box["banner"], Qt.AlignmentFlag.AlignCenter, v.banner)
        p.end()
        self.painted.emit(time.perf_counter())

    def _face_side_px(self, rect: QRectF) -> int:
        return max(int(round(rect.width() * self.ui.scale * self.devicePixelRatioF())), 1)

    def prepare_frames(self, timeout: float = 30.0) -> None:
        """Wait until every face level is ready at the current size (screenshots, benchmarks)."""
        _, lw, lh = self._transform()
        self.frames.set_side(self._face_side_px(self._layout(lw, lh)["face"]))
        self.frames.wait_ready(timeout)

    def _paint_face(self, p: QPainter, rect: QRectF) -> None:
        # Frames are prepared at their on-screen pixel size, so the blit does not resample.
        px = self.ui.scale * self.devicePixelRatioF()
        self.frames.set_side(self._face_side_px(rect))
        img = self.frames.image(self.intensity)
        if img is not None:
            w, h = img.width() / px, img.height() / px
            p.drawImage(QRectF(rect.center().x() - w / 2, rect.center().y() - h / 2, w, h), img)

    def _bar_y(self, bar: QRectF, force_n: float) -> float:
        frac = min(max(force_n / self.full_scale_n, 0.0), 1.0) if self.full_scale_n > 0 else 0.0
        return bar.bottom() - frac * bar.height()

    def _paint_bar(self, p: QPainter, bar: QRectF, lh: float) -> None:
        v = self.view
        p.setPen(Qt.PenStyle.NoPen)
        p.setBrush(QColor(52, 58, 72))
        p.drawRect(bar)
        top = self._bar_y(bar, v.force_n)
        if v.force_n > 0:
            p.setBrush(RED if v.reached else GREEN)
            p.drawRect(QRectF(bar.left(), top, bar.width(), bar.bottom() - top))
        p.setPen(QPen(DIM, 2))
        p.setBrush(Qt.BrushStyle.NoBrush)
        p.drawRect(bar)
        if v.target_n is not None:
            y = self._bar_y(bar, v.target_n)
            p.setPen(QPen(TEXT, max(lh * 0.006, 3)))
            p.drawLine(QPointF(bar.left() - bar.width() * 0.35, y), QPointF(bar.right() + bar.width() * 0.35, y))
            p.setFont(self._font("target", lh * 0.03))
            # Left of the bar: there is room between the bar and the face in any orientation.
            p.drawText(QRectF(bar.left() - bar.width() * 0.45 - lh * 0.2, y - lh * 0.03, lh * 0.2, lh * 0.06),
                       Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter, f"{v.target_n:g} N")

    def _paint_texts(self, p: QPainter, box: dict[str, QRectF], lh: float) -> None:
        v = self.view
        prompt, detail = v.texts()
        p.setPen(RED if v.answer == Answer.DISAGREE else GREEN if v.answer == Answer.AGREE else TEXT)
        p.setFont(self._font("prompt", lh * 0.075, True))
        p.drawText(box["prompt"], Qt.AlignmentFlag.AlignCenter, prompt)
        p.setPen(DIM)
        p.setFont(self._font("detail", lh * 0.032))
        if v.countdown_s is not None and v.state == "select" and v.answer is None:
            detail = f"{detail}   {math.ceil(max(v.countdown_s, 0)):d} s".strip()
        p.drawText(box["detail"], Qt.AlignmentFlag.AlignCenter, detail)
        if v.trial_text:
            p.setFont(self._font("counter", lh * 0.035))
            p.drawText(box["counter"], Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, v.trial_text)

    def _paint_buttons(self, p: QPainter, box: dict[str, QRectF], lh: float) -> None:
        p.setFont(self._font("button", lh * 0.04, True))
        for name, key, colour, label in (("agree", self.agree_key, GREEN, "Agree"),
                                         ("disagree", self.disagree_key, RED, "Disagree")):
            r = box[name]
            p.setPen(Qt.PenStyle.NoPen)
            p.setBrush(colour.darker(130))
            p.drawRoundedRect(r, r.height() * 0.2, r.height() * 0.2)
            p.setPen(TEXT)
            p.drawText(r, Qt.AlignmentFlag.AlignCenter, f"{label}  ({key})")
            self._buttons[key] = r

    def _paint_mapping(self, p: QPainter, rect: QRectF, lw: float, lh: float) -> None:
        """The learned force-to-sound mapping in place of the face, at the end."""
        rows = self.view.mapping
        p.setPen(TEXT)
        p.setFont(self._font("map-title", lh * 0.045, True))
        p.drawText(QRectF(0, rect.top(), lw, lh * 0.07), Qt.AlignmentFlag.AlignCenter, "Learned sound for each force")
        with_voice = any(r.voice for r in rows)
        header = (("Voice",) if with_voice else ()) + ("Force", "Loudness", "Pitch", "P(Agree)")
        xs = [0.14, 0.32, 0.50, 0.66, 0.82] if with_voice else [0.22, 0.42, 0.60, 0.78]
        line_h = min(lh * 0.06, (rect.bottom() - rect.top() - lh * 0.10) / (len(rows) + 1))
        p.setFont(self._font(f"map{int(line_h)}", line_h * 0.6))
        y = rect.top() + lh * 0.09
        p.setPen(DIM)
        for x, h in zip(xs, header):
            p.drawText(QRectF(lw * x - 120, y, 240, line_h), Qt.AlignmentFlag.AlignCenter, h)
        p.setPen(TEXT)
        for r in rows:
            y += line_h
            db = 20 * math.log10(r.amplitude) if r.amplitude > 0 else -math.inf
            cells = ((r.voice,) if with_voice else ()) + (
                f"{r.force_n:g} N", f"{db:.1f} dB", f"x{r.pitch:.2f}",
                "-" if math.isnan(r.p_agree) else f"{r.p_agree:.2f}")
            for x, c in zip(xs, cells):
                p.drawText(QRectF(lw * x - 120, y, 240, line_h), Qt.AlignmentFlag.AlignCenter, c)

    def _closing(self) -> None:
        self.frames.close()

    # ------------------------------------------------------------------ input

    def button_at(self, pos) -> str | None:
        """The answer key of the touch button under window position `pos`, if any."""
        q = self._logical(pos)
        return next((key for key, r in self._buttons.items() if r.contains(q)), None)

    def mousePressEvent(self, event) -> None:  # noqa: N802
        key = self.button_at(event.position())
        if key is not None:
            self.answered.emit(key)
        else:
            self.pressed.emit(True)

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        self.pressed.emit(False)

    # ------------------------------------------------------------------ checks

    def bar_colour_at(self, image: QImage, force_n: float) -> QColor:
        """The colour of the bar just below `force_n` in a grab of this window (for tests)."""
        t, lw, lh = self._transform()
        bar = self._layout(lw, lh)["bar"]
        y = min(self._bar_y(bar, force_n) + bar.height() * 0.02, bar.bottom() - 2)
        pt = t.map(QPointF(bar.center().x(), y))
        dpr = image.devicePixelRatio()
        return image.pixelColor(int(pt.x() * dpr), int(pt.y() * dpr))

    def face_rect_in_window(self) -> QRectF:
        t, lw, lh = self._transform()
        return t.mapRect(self._layout(lw, lh)["face"])

    def region_in_window(self, name: str) -> QRectF:
        t, lw, lh = self._transform()
        return t.mapRect(self._layout(lw, lh)[name])
