"""The built-in face: a male or female face drawn with QPainter from the pain action units.

Drawn in a 1000 x 1000 design space (scaled to the requested pixel size), one QImage per
integer intensity level, cached. QImage painting is thread-safe in Qt, so frames can be
rendered off the UI thread (`DrawnFace.preload`). Licence-clean: no third-party artwork.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QImage, QPainter, QPainterPath, QPen, QRadialGradient

from robopatient.face.units import ActionUnits, action_units, frame_index

DESIGN = 1000.0  # design-space side; everything below is in these units


@dataclass(frozen=True)
class Style:
    name: str
    skin: QColor
    skin_shadow: QColor
    hair: QColor
    lips: QColor
    iris: QColor
    brow_width: float  # stroke width of the brows
    jaw_half_width: float  # half width of the jaw line (narrower for the female face)
    long_hair: bool
    lashes: bool


STYLES = {
    "male": Style("male", QColor(222, 176, 142), QColor(184, 134, 104), QColor(58, 40, 30),
                  QColor(176, 104, 92), QColor(84, 62, 40), 17.0, 175.0, False, False),
    "female": Style("female", QColor(238, 198, 172), QColor(204, 154, 128), QColor(112, 62, 36),
                    QColor(190, 82, 96), QColor(62, 96, 120), 10.0, 150.0, True, True),
}


def _mix(a: QColor, b: QColor, t: float) -> QColor:
    t = min(max(t, 0.0), 1.0)
    return QColor(round(a.red() + (b.red() - a.red()) * t), round(a.green() + (b.green() - a.green()) * t),
                  round(a.blue() + (b.blue() - a.blue()) * t), round(a.alpha() + (b.alpha() - a.alpha()) * t))


def _alpha(c: QColor, a: float) -> QColor:
    out = QColor(c)
    out.setAlphaF(min(max(a, 0.0), 1.0))
    return out


def _head_path(s: Style) -> QPainterPath:
    j = s.jaw_half_width
    p = QPainterPath(QPointF(500, 150))
    p.cubicTo(680, 150, 770, 280, 765, 450)  # crown to right temple
    p.cubicTo(762, 590, 730, 680, 500 + j, 760)  # right cheek to jaw
    p.cubicTo(500 + j * 0.55, 815, 560, 845, 500, 848)  # jaw to chin
    p.cubicTo(440, 845, 500 - j * 0.55, 815, 500 - j, 760)
    p.cubicTo(270, 680, 238, 590, 235, 450)
    p.cubicTo(230, 280, 320, 150, 500, 150)
    return p


def _draw_hair_back(p: QPainter, s: Style) -> None:
    if not s.long_hair:
        return
    path = QPainterPath(QPointF(500, 110))
    path.cubicTo(760, 110, 850, 330, 830, 560)
    path.cubicTo(815, 760, 850, 880, 780, 960)
    path.lineTo(220, 960)
    path.cubicTo(150, 880, 185, 760, 170, 560)
    path.cubicTo(150, 330, 240, 110, 500, 110)
    p.setPen(Qt.PenStyle.NoPen)
    p.setBrush(s.hair.darker(115))
    p.drawPath(path)


def _draw_hair_front(p: QPainter, s: Style) -> None:
    p.setPen(Qt.PenStyle.NoPen)
    p.setBrush(s.hair)
    path = QPainterPath(QPointF(228, 470))
    if s.long_hair:  # parted hair falling past the temples
        path.cubicTo(205, 260, 330, 120, 500, 122)
        path.cubicTo(670, 120, 795, 260, 772, 470)
        path.cubicTo(745, 380, 700, 300, 560, 250)
        path.cubicTo(530, 245, 515, 238, 505, 225)
        path.cubicTo(460, 290, 360, 290, 300, 330)
        path.cubicTo(262, 360, 240, 410, 228, 470)
    else:  # short hair with a straight hairline
        path = QPainterPath(QPointF(240, 420))
        path.cubicTo(215, 230, 330, 120, 500, 118)
        path.cubicTo(670, 120, 785, 230, 760, 420)
        path.cubicTo(745, 340, 720, 300, 690, 285)
        path.cubicTo(600, 255, 400, 255, 310, 285)
        path.cubicTo(280, 300, 255, 340, 240, 420)
    p.drawPath(path)


def _draw_ears(p: QPainter, s: Style) -> None:
    p.setPen(QPen(s.skin_shadow, 4))
    p.setBrush(s.skin)
    for cx in (232, 768):
        p.drawEllipse(QRectF(cx - 32, 420, 64, 130))


def _draw_neck(p: QPainter, s: Style) -> None:
    p.setPen(Qt.PenStyle.NoPen)
    p.setBrush(s.skin_shadow)
    w = s.jaw_half_width * 0.62
    path = QPainterPath(QPointF(500 - w, 760))
    path.lineTo(500 + w, 760)
    path.cubicTo(500 + w, 880, 500 + w + 30, 940, 500 + w + 150, 1000)
    path.lineTo(500 - w - 150, 1000)
    path.cubicTo(500 - w - 30, 940, 500 - w, 880, 500 - w, 760)
    p.drawPath(path)


def _draw_skin(p: QPainter, s: Style, au: ActionUnits) -> None:
    head = _head_path(s)
    grad = QRadialGradient(QPointF(470, 430), 420)
    grad.setColorAt(0.0, s.skin.lighter(106))
    grad.setColorAt(0.75, s.skin)
    grad.setColorAt(1.0, s.skin_shadow)
    p.setPen(QPen(s.skin_shadow.darker(110), 3))
    p.setBrush(QBrush(grad))
    p.drawPath(head)
    # Flushed, raised cheeks (AU6) and strain: a reddening that grows with the cheek raise.
    flush = 0.10 + 0.35 * au.cheek_raise
    for cx in (365, 635):
        g = QRadialGradient(QPointF(cx, 590 - 25 * au.cheek_raise), 110)
        g.setColorAt(0.0, _alpha(QColor(210, 90, 90), flush))
        g.setColorAt(1.0, _alpha(QColor(210, 90, 90), 0.0))
        p.setPen(Qt.PenStyle.NoPen)
        p.setBrush(QBrush(g))
        p.drawEllipse(QPointF(cx, 590 - 25 * au.cheek_raise), 110, 110)


def _eye_geometry(au: ActionUnits) -> tuple[float, float]:
    """(upper lid height, lower lid height) of the eye opening in design units."""
    upper = 30.0 * (1.0 - 0.88 * au.eye_closure) * (1.0 - 0.30 * au.cheek_raise)
    lower = 18.0 * (1.0 - 0.65 * au.cheek_raise)
    return max(upper, 1.5), max(lower, 1.5)


def _draw_eye(p: QPainter, s: Style, au: ActionUnits, cx: float, side: int) -> None:
    cy = 478 - 6 * au.cheek_raise
    half_w = 58.0 - 6.0 * au.cheek_raise
    up, low = _eye_geometry(au)
    opening = QPainterPath(QPointF(cx - half_w, cy))
    opening.cubicTo(cx - half_w * 0.5, cy - up * 1.25, cx + half_w * 0.5, cy - up * 1.25, cx + half_w, cy)
    opening.cubicTo(cx + half_w * 0.5, cy + low * 1.25, cx - half_w * 0.5, cy + low * 1.25, cx - half_w, cy)
    # Sclera, iris and pupil, clipped to the lid opening so closing lids cover them.
    p.save()
    p.setPen(Qt.PenStyle.NoPen)
    p.setBrush(QColor(246, 244, 240))
    p.drawPath(opening)
    p.setClipPath(opening)
    p.setBrush(s.iris)
    p.drawEllipse(QPointF(cx, cy), 23, 23)
    p.setBrush(QColor(20, 16, 14))
    p.drawEllipse(QPointF(cx, cy), 10, 10)
    p.setBrush(QColor(255, 255, 255, 200))
    p.drawEllipse(QPointF(cx - 7, cy - 8), 4, 4)
    p.restore()
    # Upper lid line (heavier when lids squeeze) and lashes.
    lid = QPainterPath(QPointF(cx - half_w, cy))
    lid.cubicTo(cx - half_w * 0.5, cy - up * 1.25, cx + half_w * 0.5, cy - up * 1.25, cx + half_w, cy)
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.setPen(QPen(QColor(60, 40, 32), 5 + 3 * au.eye_closure, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
    p.drawPath(lid)
    if s.lashes:
        p.setPen(QPen(QColor(40, 28, 24), 3, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
        outer = cx + side * half_w
        for k in range(3):
            x = outer - side * (6 + 9 * k)
            y = cy - up * (0.45 + 0.2 * k)
            p.drawLine(QPointF(x, y), QPointF(x + side * 12, y - 10))
    # Lower lid fold: the tightened, raised lower lid (AU7) shows as a crease under the eye.
    p.setPen(QPen(_alpha(s.skin_shadow.darker(120), 0.25 + 0.6 * au.cheek_raise), 3))
    crease = QPainterPath(QPointF(cx - half_w * 0.85, cy + low + 6))
    crease.quadTo(cx, cy + low * 2.2 + 16, cx + half_w * 0.85, cy + low + 6)
    p.drawPath(crease)
    # Crow's feet at the outer corner with the cheek raise (AU6).
    if au.cheek_raise > 0.05:
        p.setPen(QPen(_alpha(s.skin_shadow.darker(125), 0.7 * au.cheek_raise), 3, Qt.PenStyle.SolidLine,
                      Qt.PenCapStyle.RoundCap))
        ox = cx + side * (half_w + 8)
        for k, dy in enumerate((-14, 0, 14)):
            p.drawLine(QPointF(ox, cy + dy * 0.6), QPointF(ox + side * (22 + 4 * (k == 1)), cy + dy * 1.3))


def _draw_brows(p: QPainter, s: Style, au: ActionUnits) -> None:
    b = au.brow_lower
    for side in (-1, 1):
        inner = QPointF(500 + side * (54 - 22 * b), 402 + 46 * b)
        peak = QPointF(500 + side * 110, 384 + 26 * b)
        outer = QPointF(500 + side * 168, 410 + 8 * b)
        path = QPainterPath(inner)
        path.quadTo(peak, outer)
        p.setPen(QPen(s.hair.darker(120), s.brow_width + 4 * b, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
        p.setBrush(Qt.BrushStyle.NoBrush)
        p.drawPath(path)
    # Vertical furrows between the lowered brows (AU4).
    if b > 0.05:
        p.setPen(QPen(_alpha(s.skin_shadow.darker(130), 0.85 * b), 4, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
        for x in (486, 514):
            path = QPainterPath(QPointF(x, 392 + 18 * b))
            path.quadTo(x + (x - 500) * 0.4, 425 + 18 * b, x, 455 + 10 * b)
            p.drawPath(path)


def _draw_nose(p: QPainter, s: Style, au: ActionUnits) -> None:
    w = au.nose_wrinkle
    lift = 12 * w  # the nose wrinkler pulls the nostrils up
    shade = s.skin_shadow.darker(115)
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.setPen(QPen(_alpha(shade, 0.55), 4, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
    for side in (-1, 1):  # sides of the bridge
        path = QPainterPath(QPointF(500 + side * 26, 480))
        path.cubicTo(500 + side * 30, 530, 500 + side * 36, 560, 500 + side * 46, 590 - lift)
        p.drawPath(path)
    # Nostril wings and the nose tip.
    p.setPen(QPen(shade, 5, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
    tip = QPainterPath(QPointF(455 - 8 * w, 600 - lift))
    tip.cubicTo(440 - 8 * w, 630 - lift, 480, 640 - lift, 500, 628 - lift)
    tip.cubicTo(520, 640 - lift, 560 + 8 * w, 630 - lift, 545 + 8 * w, 600 - lift)
    p.drawPath(tip)
    p.setPen(Qt.PenStyle.NoPen)
    p.setBrush(_alpha(QColor(90, 50, 40), 0.55))
    for side in (-1, 1):
        p.drawEllipse(QPointF(500 + side * 22, 624 - lift), 11 + 2 * w, 6)
    # Horizontal wrinkles across the bridge (AU9).
    if w > 0.05:
        p.setPen(QPen(_alpha(shade.darker(115), 0.8 * w), 3, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
        for k, y in enumerate((468, 484, 500)):
            half = 22 - 3 * k
            path = QPainterPath(QPointF(500 - half, y + 4))
            path.quadTo(500, y - 4, 500 + half, y + 4)
            p.drawPath(path)


def _mouth_shape(s: Style, au: ActionUnits) -> tuple[float, float, float, float, float]:
    """(half width, corner y, upper-lip y, lower-lip y, lip thickness) of the mouth."""
    half_w = 70 + 42 * au.lip_stretch
    corner_y = 712 + 4 * au.lip_stretch  # corners pulled out and slightly down
    upper_y = 700 - 24 * au.nose_wrinkle  # AU10 raises the upper lip
    lower_y = 714 + 40 * au.mouth_open + 8 * au.lip_stretch
    thick = 14 if s.name == "female" else 10
    return half_w, corner_y, upper_y, lower_y, thick


def _draw_mouth(p: QPainter, s: Style, au: ActionUnits) -> None:
    half_w, cy, up, low, thick = _mouth_shape(s, au)
    gap = low - up
    # The pain grimace is a stretched, squared opening (AU10 + AU20), not a round "oh".
    sq = 0.6 + 0.3 * au.lip_stretch
    inner = QPainterPath(QPointF(500 - half_w, cy))
    inner.cubicTo(500 - half_w * sq, up - 2, 500 + half_w * sq, up - 2, 500 + half_w, cy)
    inner.cubicTo(500 + half_w * sq, low + 4, 500 - half_w * sq, low + 4, 500 - half_w, cy)
    if gap > 16:
        p.setPen(Qt.PenStyle.NoPen)
        p.setBrush(QColor(70, 22, 26))
        p.drawPath(inner)
        p.save()
        p.setClipPath(inner)
        p.setBrush(QColor(240, 236, 226))  # upper and lower teeth, clenched apart
        tooth_h = 22 + 12 * au.nose_wrinkle
        p.drawRect(QRectF(500 - half_w * 0.8, up - 4, half_w * 1.6, tooth_h))
        if au.mouth_open > 0.2:
            p.drawRect(QRectF(500 - half_w * 0.7, low - 8 - 8 * au.mouth_open, half_w * 1.4, 16))
        p.setPen(QPen(QColor(196, 188, 176), 2))
        for k in range(-3, 4):
            x = 500 + k * half_w * 0.2
            p.drawLine(QPointF(x, up - 4), QPointF(x, up - 4 + tooth_h))
        p.restore()
    # Lips around the opening.
    upper = QPainterPath(QPointF(500 - half_w - 4, cy))
    upper.cubicTo(500 - half_w * 0.6, up - thick * 1.6, 500 - 14, up - thick * 1.4, 500, up - thick * 1.0)
    upper.cubicTo(500 + 14, up - thick * 1.4, 500 + half_w * 0.6, up - thick * 1.6, 500 + half_w + 4, cy)
    upper.cubicTo(500 + half_w * 0.6, up - 2, 500 - half_w * 0.6, up - 2, 500 - half_w - 4, cy)
    lower = QPainterPath(QPointF(500 - half_w - 4, cy))
    lower.cubicTo(500 - half_w * 0.55, low + 4, 500 + half_w * 0.55, low + 4, 500 + half_w + 4, cy)
    lower.cubicTo(500 + half_w * 0.55, low + thick * 2.2 + 4, 500 - half_w * 0.55, low + thick * 2.2 + 4,
                  500 - half_w - 4, cy)
    p.setPen(QPen(s.lips.darker(125), 2))
    p.setBrush(s.lips)
    p.drawPath(upper)
    p.setBrush(s.lips.lighter(108))
    p.drawPath(lower)
    if gap <= 16:  # closed mouth: the line between the lips
        p.setPen(QPen(s.lips.darker(170), 4, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
        p.setBrush(Qt.BrushStyle.NoBrush)
        line = QPainterPath(QPointF(500 - half_w, cy))
        line.cubicTo(500 - half_w * 0.5, (up + low) / 2, 500 + half_w * 0.5, (up + low) / 2, 500 + half_w, cy)
        p.drawPath(line)


def _draw_folds(p: QPainter, s: Style, au: ActionUnits) -> None:
    """Nasolabial folds from the nose wings to the mouth corners, deepened by AU9/10 and AU6."""
    depth = 0.18 + 0.82 * max(au.nose_wrinkle, 0.7 * au.cheek_raise)
    half_w, cy, *_ = _mouth_shape(s, au)
    lift = 12 * au.nose_wrinkle
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.setPen(QPen(_alpha(s.skin_shadow.darker(120), depth), 3 + 3 * depth, Qt.PenStyle.SolidLine,
                  Qt.PenCapStyle.RoundCap))
    for side in (-1, 1):
        path = QPainterPath(QPointF(500 + side * 62, 598 - lift))
        path.cubicTo(500 + side * (half_w + 30), 630 - lift, 500 + side * (half_w + 28), 680,
                     500 + side * (half_w + 12), cy + 22)
        p.drawPath(path)


def paint_face(p: QPainter, au: ActionUnits, style: Style, side_px: float) -> None:
    """Draw the whole face for `au` into a square of `side_px` at the painter's origin."""
    p.save()
    p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
    p.scale(side_px / DESIGN, side_px / DESIGN)
    _draw_hair_back(p, style)
    _draw_neck(p, style)
    _draw_ears(p, style)
    _draw_skin(p, style, au)
    _draw_hair_front(p, style)
    _draw_folds(p, style, au)
    for cx, side in ((395, -1), (605, 1)):
        _draw_eye(p, style, au, cx, side)
    _draw_brows(p, style, au)
    _draw_nose(p, style, au)
    _draw_mouth(p, style, au)
    p.restore()


class DrawnFace:
    """The built-in face; `image(intensity)` gives a cached QImage per integer level."""

    def __init__(self, style: str = "male", size_px: int = 512, levels: int = 101):
        if style not in STYLES:
            raise ValueError(f"unknown drawn face style {style!r}; expected one of {', '.join(STYLES)}")
        if size_px < 16:
            raise ValueError(f"face size must be at least 16 px, got {size_px}")
        self.style = STYLES[style]
        self.name = f"drawn-{style}"
        self.size_px = int(size_px)
        self.levels = int(levels)
        self._cache: dict[int, QImage] = {}
        self._lock = threading.Lock()

    @property
    def size(self) -> tuple[int, int]:
        return self.size_px, self.size_px

    def render(self, intensity: float, size_px: int | None = None) -> QImage:
        """A fresh (uncached) render at any size."""
        side = int(size_px or self.size_px)
        img = QImage(side, side, QImage.Format.Format_ARGB32_Premultiplied)
        img.fill(Qt.GlobalColor.transparent)
        p = QPainter(img)
        paint_face(p, action_units(intensity), self.style, side)
        p.end()
        return img

    def level(self, intensity: float) -> int:
        return frame_index(intensity, self.levels)

    def image(self, intensity: float) -> QImage:
        k = self.level(intensity)
        with self._lock:
            img = self._cache.get(k)
        if img is None:
            img = self.render(100.0 * k / max(self.levels - 1, 1))
            with self._lock:
                self._cache[k] = img
        return img

    def frame(self, index: int) -> QImage:
        return self.image(100.0 * index / max(self.levels - 1, 1))

    def preload(self) -> None:
        for k in range(self.levels):
            self.frame(k)

