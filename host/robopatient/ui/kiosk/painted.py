"""A kiosk screen painted by hand under one transform: rotation, mirror and scale for projection.

The participant window (study) and the trainee window (teaching) paint everything in one
paintEvent, in logical coordinates; `content_transform` maps them to the window, and touches are
hit-tested through its inverse. Fonts are sized from the logical height and cached per size.
"""

from __future__ import annotations

from PySide6.QtCore import QPointF, Qt
from PySide6.QtGui import QColor, QFont, QTransform
from PySide6.QtWidgets import QWidget

from robopatient.config import UIConfig

BACKGROUND = QColor(24, 28, 38)
GREEN = QColor(46, 204, 113)
RED = QColor(231, 76, 60)
TEXT = QColor(240, 240, 240)
DIM = QColor(170, 176, 190)


def content_transform(width: float, height: float, rotation_deg: int, mirror: bool,
                      scale: float) -> tuple[QTransform, float, float]:
    """Window -> logical content transform, and the logical (width, height) it shows.

    Rotation by +-90 swaps the logical width and height, so the content fills the screen.
    """
    rot = rotation_deg % 360
    lw, lh = (height, width) if rot in (90, 270) else (width, height)
    t = QTransform()
    t.translate(width / 2, height / 2)
    t.rotate(rot)
    if mirror:
        t.scale(-1, 1)
    t.scale(scale, scale)
    t.translate(-lw / 2, -lh / 2)
    return t, lw, lh


class FontCache:
    """Fonts by name, sized in pixels; all dropped when the height they were sized for changes
    (a QFont per text per frame would cost more than the drawing)."""

    def __init__(self) -> None:
        self._fonts: dict[str, QFont] = {}
        self._height = 0.0

    def follow(self, height: float) -> None:
        if height != self._height:
            self._fonts.clear()
            self._height = height

    def __call__(self, name: str, px: float, bold: bool = False) -> QFont:
        f = self._fonts.get(name)
        if f is None:
            f = QFont("DejaVu Sans")
            f.setPixelSize(max(int(px), 8))
            f.setBold(bold)
            self._fonts[name] = f
        return f


class PaintedScreen(QWidget):
    """Base of the hand-painted kiosk screens: the transform, fonts, the kiosk's close guard."""

    def __init__(self, ui: UIConfig):
        super().__init__()
        self.setWindowTitle("Robopatient")
        self.ui = ui
        self._font = FontCache()
        self.allow_close = True  # the kiosk sets False until it quits
        self.setAttribute(Qt.WidgetAttribute.WA_OpaquePaintEvent)
        self.setMinimumSize(320, 240)
        if ui.hide_cursor:
            self.setCursor(Qt.CursorShape.BlankCursor)

    def _transform(self) -> tuple[QTransform, float, float]:
        return content_transform(self.width(), self.height(), self.ui.rotation_deg, self.ui.mirror, self.ui.scale)

    def _fonts_for(self, lh: float) -> None:
        """Call at the start of each paint: fonts follow the window height."""
        self._font.follow(lh)

    def _logical(self, pos) -> QPointF:
        """A window position in logical content coordinates."""
        t, _, _ = self._transform()
        inv, ok = t.inverted()
        return inv.map(QPointF(pos)) if ok else QPointF(pos)

    def closeEvent(self, event) -> None:  # noqa: N802 (Qt name)
        if not self.allow_close:  # the kiosk: Alt+F4 on the participant screen does nothing
            event.ignore()
            return
        self._closing()
        super().closeEvent(event)

    def _closing(self) -> None:
        """Release resources (subclasses)."""
