"""A debrief as a PNG, drawn by the kiosk's own debrief painter (debrief_paint) on an offscreen image:
`teach run` writes one beside each debrief.json, `teach report` for past exams."""

from __future__ import annotations

import os
from pathlib import Path

SIZE = (1600, 1000)  # the trainee screen's landscape proportions (16:10)


def write_debrief_png(debrief: dict, abdomen, path: str | Path, size: tuple[int, int] = SIZE) -> Path:
    """Draw `debrief` (a debrief.json dict) for the abdomen map `abdomen` (teaching.abdomen.AbdomenMap)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")  # a headless run needs no display
    from PySide6.QtCore import QRectF
    from PySide6.QtGui import QGuiApplication, QImage, QPainter

    from robopatient.ui.kiosk.painted import BACKGROUND, FontCache
    from robopatient.ui.teach.abdomen_paint import MapGeometry
    from robopatient.ui.teach.debrief_paint import Ink, paint_debrief

    app = QGuiApplication.instance() or QGuiApplication(["robopatient"])  # noqa: F841 (fonts need one)
    w, h = size
    image = QImage(w, h, QImage.Format.Format_ARGB32)
    image.fill(BACKGROUND)
    fonts = FontCache()
    fonts.follow(h)
    p = QPainter(image)
    p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
    paint_debrief(p, Ink(p, fonts), QRectF(6, 6, w - 12, h - 12), debrief, MapGeometry(abdomen))
    p.end()
    path = Path(path)
    if not image.save(str(path)):
        raise OSError(f"{path}: cannot write the debrief picture")
    return path
