"""The abdomen map drawn in body coordinates: nine regions, coverage, the hand, path and pain events.

Body coordinates come from the teaching package's AbdomenMap (u from the patient's right edge
to the left, v from the head to the feet, both 0..1), so the map looks the same whatever the
phantom's orientation on the plate. On screen the patient faces the viewer: head up, the
patient's right on the viewer's left (as in every anatomy atlas). The painter is shared by the
trainee screen, the instructor console and the debrief viewer; it does no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QFont, QPainter, QPainterPath, QPen

from robopatient.teaching.abdomen import REGION_TITLES, REGIONS, AbdomenMap

SKIN = QColor(72, 78, 96)
UNCOVERED = QColor(58, 64, 80)
LIGHT = QColor(93, 173, 226)  # touched lightly
DEEP = QColor(26, 82, 170)  # palpated deeply (implies at least that depth)
EDGE = QColor(150, 158, 176)
HAND = QColor(255, 214, 10)
TAPPED = QColor(46, 204, 113)
TENDER = QColor(231, 76, 60)
EVENT = {"level": QColor(231, 76, 60), "rebound": QColor(255, 140, 0), "referred": QColor(155, 89, 182)}


@dataclass(frozen=True)
class MapView:
    """What one drawing of the map shows (plain data)."""

    regions: bool = True  # False: the phantom outline only (assessment: the map is hidden)
    labels: bool = False  # region names inside the regions ("where does it hurt?")
    light: frozenset[str] = frozenset()
    deep: frozenset[str] = frozenset()
    hand_uv: tuple[float, float] | None = None
    pressing: bool = False
    path_uv: tuple[tuple[tuple[float, float], ...], ...] = ()  # strokes (one per press) of (u, v)
    events: tuple[tuple[float, float, str], ...] = ()  # (u, v, kind: level, rebound, referred)
    links: tuple[tuple[float, float, float, float], ...] = ()  # referred pain: (hand u, v) -> (felt u, v)
    tender: frozenset[str] = frozenset()  # outlined (debrief)
    selected: str | frozenset[str] | None = None  # the region(s) named
    orient: bool = False  # "head" and "patient's right" marked on the map


@dataclass
class MapGeometry:
    """Where the map sits on screen, from an AbdomenMap (teaching.abdomen) and a bounding rect."""

    abdomen: AbdomenMap
    rect: QRectF = field(default_factory=QRectF)
    _boxes: dict = field(default_factory=dict, repr=False)  # region -> on-screen box, for self.rect
    _aspect: tuple[float, float] | None = field(default=None, repr=False)

    def fit(self, bounds: QRectF) -> QRectF:
        """The largest rect of the phantom's proportions centred in `bounds`; remembered for hits."""
        w, h = self.aspect()
        side = min(bounds.width() / w, bounds.height() / h)
        rect = QRectF(bounds.center().x() - side * w / 2, bounds.center().y() - side * h / 2, side * w, side * h)
        if rect != self.rect:  # the boxes are cached per placement: painting runs at display rate
            self.rect, self._boxes = rect, {}
        return self.rect

    def aspect(self) -> tuple[float, float]:
        """(across the patient, head to feet) of the phantom, relative."""
        if self._aspect is None:
            self._aspect = self._measure_aspect()
        return self._aspect

    def _measure_aspect(self) -> tuple[float, float]:
        a = self.abdomen
        x0, y0 = a.to_plate(0.0, 0.0)
        x1, y1 = a.to_plate(1.0, 0.0)
        x2, y2 = a.to_plate(0.0, 1.0)
        across, along = math.hypot(x1 - x0, y1 - y0), math.hypot(x2 - x0, y2 - y0)
        top = max(across, along, 1e-9)
        return across / top, along / top

    def point(self, u: float, v: float) -> QPointF:
        r = self.rect
        return QPointF(r.left() + u * r.width(), r.top() + v * r.height())

    def box(self, name: str) -> QRectF:
        box = self._boxes.get(name)
        if box is None:
            u0, v0, u1, v1 = self.abdomen.region_box(name)
            box = self._boxes[name] = QRectF(self.point(u0, v0), self.point(u1, v1)).normalized()
        return box

    def uv_at(self, q: QPointF) -> tuple[float, float] | None:
        r = self.rect
        if r.isEmpty() or not r.contains(q):
            return None
        return (q.x() - r.left()) / r.width(), (q.y() - r.top()) / r.height()

    def plate_at(self, q: QPointF) -> tuple[float, float] | None:
        """The plate position (mm) under a logical point, or None off the phantom."""
        uv = self.uv_at(q)
        if uv is None:
            return None
        x, y = self.abdomen.to_plate(*uv)
        return float(x), float(y)

    def region_at(self, q: QPointF) -> str | None:
        xy = self.plate_at(q)
        return None if xy is None else self.abdomen.region_at(*xy)


INNER = 0.28  # the deep square's inset, as a fraction of the region's size


def region_colours(name: str, view: MapView) -> tuple[QColor, QColor]:
    """(outer ring, inner square): light palpation colours the ring, deep the square, so one look
    shows both passes per region."""
    return (LIGHT if name in view.light else UNCOVERED), (DEEP if name in view.deep else UNCOVERED)


def _label(name: str) -> str:
    # Two lines for the long titles ("Right iliac fossa" -> "Right\niliac fossa").
    title = REGION_TITLES.get(name, name)
    head, _, rest = title.partition(" ")
    return f"{head}\n{rest}" if rest and len(title) > 11 else title


def paint_map(p: QPainter, geo: MapGeometry, view: MapView, font: QFont | None = None) -> None:
    """Draw the map into geo.rect (call geo.fit first)."""
    r = geo.rect
    radius = min(r.width(), r.height()) * 0.08
    outline = QPainterPath()
    outline.addRoundedRect(r, radius, radius)
    p.save()
    p.setClipPath(outline)
    p.fillRect(r, SKIN)
    line = max(r.width() * 0.006, 1.5)
    if view.regions:
        for name in REGIONS:
            box = geo.box(name).adjusted(line, line, -line, -line)
            outer, inner = region_colours(name, view)
            p.fillRect(box, outer)
            if inner != outer:
                dx, dy = box.width() * INNER, box.height() * INNER
                p.fillRect(box.adjusted(dx, dy, -dx, -dy), inner)
        p.setPen(QPen(EDGE, line))
        for name in REGIONS:
            p.drawRect(geo.box(name))
        if view.labels and font is not None:
            p.setFont(font)
            p.setPen(QColor(235, 235, 240))
            for name in REGIONS:
                p.drawText(geo.box(name).adjusted(4, 4, -4, -4),
                           Qt.AlignmentFlag.AlignCenter | Qt.TextFlag.TextWordWrap, _label(name))
        for name in view.tender:
            p.setPen(QPen(TENDER, line * 2.5, Qt.PenStyle.DashLine))
            p.setBrush(Qt.BrushStyle.NoBrush)
            p.drawRect(geo.box(name).adjusted(line * 2, line * 2, -line * 2, -line * 2))
        picked = {view.selected} if isinstance(view.selected, str) else set(view.selected or ())
        for name in picked & set(REGIONS):
            p.setPen(QPen(TAPPED, line * 3))
            p.setBrush(Qt.BrushStyle.NoBrush)
            p.drawRect(geo.box(name).adjusted(line * 4, line * 4, -line * 4, -line * 4))
    if not view.labels:  # the umbilicus, a landmark (the labels' map names the region instead)
        p.setPen(QPen(EDGE, line))
        p.setBrush(Qt.BrushStyle.NoBrush)
        p.drawEllipse(geo.point(*geo.abdomen.umbilicus), r.width() * 0.018, r.width() * 0.018)
    p.setPen(QPen(QColor(250, 250, 250, 170), line * 1.2))
    p.setBrush(Qt.BrushStyle.NoBrush)
    for stroke in view.path_uv:
        if len(stroke) > 1:
            path = QPainterPath(geo.point(*stroke[0]))
            for u, v in stroke[1:]:
                path.lineTo(geo.point(u, v))
            p.drawPath(path)
    dot = r.width() * 0.025
    for u0, v0, u1, v1 in view.links:  # where the hand was -> where the pain was felt (Rovsing's sign)
        p.setPen(QPen(EVENT["referred"], line * 1.5, Qt.PenStyle.DashLine))
        p.drawLine(geo.point(u0, v0), geo.point(u1, v1))
    for u, v, kind in view.events:
        p.setPen(QPen(QColor(20, 20, 20), line))
        p.setBrush(EVENT.get(kind, TENDER))
        c = geo.point(u, v)
        if kind == "rebound":  # a diamond: pain on release
            p.drawPolygon([c + QPointF(0, -dot * 1.2), c + QPointF(dot * 1.2, 0), c + QPointF(0, dot * 1.2),
                           c + QPointF(-dot * 1.2, 0)])
        else:
            p.drawEllipse(c, dot, dot)
    if view.hand_uv is not None:
        c = geo.point(*view.hand_uv)
        size = dot * (1.8 if view.pressing else 1.2)
        p.setPen(QPen(QColor(20, 20, 20), line * 1.5))
        p.setBrush(HAND)
        p.drawEllipse(c, size, size)
    if view.orient and font is not None:  # where the head is and which side is the patient's right
        small = QFont(font)
        small.setPixelSize(max(int(r.height() * 0.035), 8))
        p.setFont(small)
        p.setPen(QColor(250, 250, 250))
        h = r.height() * 0.06
        # Along the head edge, and along the bottom of the patient's right column (wherever they are drawn).
        head, right = geo.point(0.5, 0.03), geo.point(0.17, 0.965)
        p.drawText(QRectF(head.x() - r.width() * 0.3, head.y() - h / 2, r.width() * 0.6, h),
                   Qt.AlignmentFlag.AlignCenter,
                   "\u25b2 head")
        p.drawText(QRectF(right.x() - r.width() * 0.17, right.y() - h / 2, r.width() * 0.34, h),
                   Qt.AlignmentFlag.AlignCenter,
                   "patient's right")
    p.restore()
    p.setPen(QPen(EDGE, line * 1.5))
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.drawPath(outline)
