"""The teaching force gauge: a vertical bar with the light and deep bands and the safe limit marked."""

from __future__ import annotations

from dataclasses import dataclass

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QPainter, QPen

LIGHT_BAND = QColor(46, 204, 113)
DEEP_BAND = QColor(52, 152, 219)
OVER = QColor(231, 76, 60)
TRACK = QColor(52, 58, 72)
MARK = QColor(240, 240, 240)


@dataclass(frozen=True)
class Bands:
    """Force bands of the teaching mode (teaching config): light up to light_max_n, deep from
    deep_min_n, and nothing should exceed safe_limit_n."""

    light_max_n: float
    deep_min_n: float
    safe_limit_n: float

    @classmethod
    def from_dict(cls, d: dict) -> "Bands":
        return cls(float(d["light_max_n"]), float(d["deep_min_n"]), float(d["safe_limit_n"]))

    @property
    def full_scale_n(self) -> float:
        return self.safe_limit_n * 1.25

    def zone(self, force_n: float) -> str:
        if force_n > self.safe_limit_n:
            return "over"
        if force_n >= self.deep_min_n:
            return "deep"
        if force_n > self.light_max_n:
            return "between"
        return "light"


ZONE_COLOURS = {"light": LIGHT_BAND, "between": QColor(149, 165, 166), "deep": DEEP_BAND, "over": OVER}


def bar_y(bar: QRectF, bands: Bands, force_n: float) -> float:
    frac = min(max(force_n / bands.full_scale_n, 0.0), 1.0)
    return bar.bottom() - frac * bar.height()


def paint_gauge(p: QPainter, bar: QRectF, bands: Bands, force_n: float, label_px: float) -> list[str]:
    """Draw the gauge; returns the texts drawn (the band names beside the bar)."""
    p.setPen(Qt.PenStyle.NoPen)
    p.setBrush(TRACK)
    p.drawRect(bar)
    # Faint band areas on the track, so the target zones are visible before pressing.
    for lo, hi, colour in ((0.0, bands.light_max_n, LIGHT_BAND), (bands.deep_min_n, bands.safe_limit_n, DEEP_BAND),
                           (bands.safe_limit_n, bands.full_scale_n, OVER)):
        top, bottom = bar_y(bar, bands, hi), bar_y(bar, bands, lo)
        faint = QColor(colour)
        faint.setAlpha(70)
        p.setBrush(faint)
        p.drawRect(QRectF(bar.left(), top, bar.width(), bottom - top))
    if force_n > 0:
        top = bar_y(bar, bands, force_n)
        p.setBrush(ZONE_COLOURS[bands.zone(force_n)])
        p.drawRect(QRectF(bar.left() + bar.width() * 0.18, top, bar.width() * 0.64, bar.bottom() - top))
    p.setPen(QPen(QColor(170, 176, 190), 2))
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.drawRect(bar)
    texts = []
    f = p.font()
    f.setPixelSize(max(int(label_px), 8))
    p.setFont(f)
    for value, name, colour in ((bands.light_max_n, "light up to", LIGHT_BAND),
                                (bands.deep_min_n, "deep from", DEEP_BAND), (bands.safe_limit_n, "limit", OVER)):
        y = bar_y(bar, bands, value)
        p.setPen(QPen(colour if name != "limit" else MARK, max(label_px * 0.15, 2)))
        p.drawLine(QPointF(bar.left() - bar.width() * 0.25, y), QPointF(bar.right() + bar.width() * 0.25, y))
        p.setPen(colour)
        text = f"{name} {value:g} N"
        # Left of the bar: room between the bar and the face in any orientation.
        p.drawText(QRectF(bar.left() - bar.width() * 0.35 - label_px * 9, y - label_px, label_px * 9, label_px * 2),
                   Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter, text)
        texts.append(text)
    return texts
