"""The debrief as a picture: coverage map with the hand's path and pain events, force over time
with the bands, the checklist with ticks, crosses and tips, the score.

Drawn from the debrief's JSON dict (teaching.debrief.Debrief.to_dict(), or a debrief.json read
back), so the trainee's debrief screen and the instructor's viewer of past exams show the same
thing from the same data. `debrief_lines` gives the texts, so tests can compare them with the JSON.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QFont, QFontMetricsF, QPainter, QPainterPath, QPen

from robopatient.teaching.abdomen import REGION_TITLES, REGIONS
from robopatient.ui.teach.abdomen_paint import MapGeometry, MapView, paint_map
from robopatient.ui.teach.gauge_paint import DEEP_BAND, LIGHT_BAND, OVER, Bands

TEXT = QColor(240, 240, 240)
DIM = QColor(170, 176, 190)
PASS = QColor(46, 204, 113)
FAIL = QColor(231, 76, 60)
PANEL = QColor(34, 40, 54)

FontFn = Callable[[str, float, bool], QFont]


def case_title(debrief: dict) -> str:
    case = debrief.get("case")
    if isinstance(case, dict):
        return str(case.get("title") or case.get("name") or "")
    return str(debrief.get("case_title") or case or "")


def score_text(score) -> str:
    if score is None or (isinstance(score, float) and math.isnan(score)):
        return "-"
    return f"{float(score):.0f} / 100"


def region_title(name) -> str:
    return "no tenderness" if not name else REGION_TITLES.get(str(name), str(name))


def debrief_lines(d: dict) -> dict[str, str]:
    """The debrief's numbers as the screen words them (one place, for the screen and the tests)."""
    cov = d.get("coverage") or {}
    light, deep = cov.get("light") or (), cov.get("deep") or ()
    answer = d.get("answer") or {}
    named = answer.get("named")
    correct = answer.get("correct")
    said = region_title(named) if answer.get("answered", True) else "nothing (not answered)"
    if answer.get("kind") and answer.get("answered", True):  # a conclusion: none, regions, generalised, signs
        said = {"none": "no tenderness", "generalised": "generalised tenderness"}.get(
            answer["kind"], ", ".join(region_title(r) for r in answer.get("regions") or ()))
        if answer.get("signs"):
            said += "; signs: " + ", ".join(answer["signs"])
    duration = float(d.get("duration_s") or 0.0)
    verdict = {"pass": "PASS  ", "fail": "NOT PASSED  "}.get(str(d.get("verdict")), "")
    ps = d.get("pain_summary") or {}
    excess = (ps.get("by_cause") or {}).get("excess_force", 0)
    return {
        "title": f"Debrief: {case_title(d)}",
        "score": f"{verdict}Score {score_text(d.get('score'))}",
        "pain": (f"Pain: peak {float(ps.get('peak') or 0):.0f}, {float(ps.get('severe_s') or 0):.1f} s severe"
                 + (f"; {excess} from excess force (not tenderness)" if excess else "")) if ps else "",
        "coverage": f"Regions touched lightly {len(light)} of {len(REGIONS)}, deeply {len(deep)} of {len(REGIONS)}",
        "force": f"Maximum force {float(d.get('max_force_n') or 0.0):.1f} N, "
                 f"{float(d.get('time_above_limit_s') or 0.0):.1f} s above the limit",
        "answer": f"You named: {said}" + ("" if correct is None else (" - correct" if correct else " - not correct")),
        "tender": "Tender: " + (", ".join(region_title(r) for r in d.get("tender_regions") or ()) or "none"),
        "time": f"Time {int(duration // 60)}:{int(round(duration % 60)):02d}",
    }


class Ink:
    """Draws texts and remembers them (what the last paint said: for tests and screenshots' review)."""

    def __init__(self, p: QPainter | None, font: FontFn):
        self.p, self.font = p, font  # p None: a dry run that only measures
        self.texts: list[str] = []

    def painter(self) -> QPainter:
        """The painter, where only a real paint reaches (a dry run measures texts only)."""
        if self.p is None:
            raise RuntimeError("a dry run paints nothing")
        return self.p

    def text(self, rect: QRectF, flags, s: str, colour: QColor, font: QFont) -> None:
        if self.p is not None:
            self.p.setPen(colour)
            self.p.setFont(font)
            self.p.drawText(rect, flags, s)
        self.texts.append(s)


def strokes(path: list, gap_factor: float = 4.0) -> list[list]:
    """The hand's path (t, x, y rows while pressing) cut into one stroke per press: a time step
    much longer than the typical one is the hand lifted."""
    if not path:
        return []
    steps = sorted(b[0] - a[0] for a, b in zip(path, path[1:]))
    typical = steps[len(steps) // 2] if steps else 0.0
    out = [[path[0]]]
    for a, b in zip(path, path[1:]):
        if typical > 0 and b[0] - a[0] > gap_factor * typical:
            out.append([])
        out[-1].append(b)
    return out


def map_view_of(d: dict, to_body: Callable[[float, float], tuple[float, float]],
                felt_at: Callable[[str], tuple[float, float]] | None = None) -> MapView:
    cov = d.get("coverage") or {}
    path = tuple(tuple(to_body(x, y) for _, x, y in stroke) for stroke in strokes(d.get("path") or []))
    events, links = [], []
    for e in d.get("pain_events") or ():
        x, y = e.get("x_mm"), e.get("y_mm")
        if x is None or y is None or not (math.isfinite(x) and math.isfinite(y)):
            continue
        u, v = to_body(x, y)
        if e.get("cause") == "referred" and e.get("felt_in") in REGIONS and felt_at is not None:
            fu, fv = felt_at(e["felt_in"])  # drawn where it was felt, linked to where the hand was
            events.append((fu, fv, "referred"))
            links.append((float(u), float(v), fu, fv))
        else:
            events.append((float(u), float(v), str(e.get("kind", "level"))))
    answer = d.get("answer") or {}
    named = frozenset(answer["regions"]) if answer.get("kind") == "regions" else answer.get("named")
    return MapView(regions=True, light=frozenset(cov.get("light") or ()), deep=frozenset(cov.get("deep") or ()),
                   path_uv=path, events=tuple(events), links=tuple(links),
                   tender=frozenset(d.get("tender_regions") or ()), selected=named or None, orient=True, labels=True)


def paint_force(p: QPainter, ink: Ink, rect: QRectF, d: dict, bands: Bands | None, px: float) -> None:
    """Force over the exam's time, the bands as coloured zones, pain events as ticks."""
    p.fillRect(rect, PANEL)
    series = d.get("force") or []
    t = [float(a) for a, _ in series]
    f = [float(b) for _, b in series]
    t_end = max(t[-1] if t else 0.0, float(d.get("duration_s") or 0.0), 1e-3)
    top = max(max(f, default=0.0) * 1.1, (bands.safe_limit_n * 1.2) if bands else 1.0, 1.0)
    plot = rect.adjusted(px * 3.2, px * 1.6, -px * 0.8, -px * 1.8)

    def at(ti: float, fi: float) -> QPointF:
        return QPointF(plot.left() + plot.width() * ti / t_end, plot.bottom() - plot.height() * min(fi, top) / top)

    small = ink.font("dbf-axis", px * 0.8, False)
    if bands is not None:
        for lo, hi, colour in ((0.0, bands.light_max_n, LIGHT_BAND), (bands.deep_min_n, bands.safe_limit_n, DEEP_BAND),
                               (bands.safe_limit_n, top, OVER)):
            c = QColor(colour)
            c.setAlpha(60)
            p.fillRect(QRectF(at(0, hi), at(t_end, lo)), c)
        last_y = None
        for v in (bands.safe_limit_n, bands.deep_min_n, bands.light_max_n):
            y = at(0, v).y()
            if last_y is None or abs(y - last_y) > px:  # labels that would overlap: the higher one only
                ink.text(QRectF(rect.left(), y - px, px * 3.0, px * 2),
                         Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter, f"{v:g}",
                         DIM, small)
                last_y = y
    if len(t) > 1:
        path = QPainterPath(at(t[0], f[0]))
        for ti, fi in zip(t[1:], f[1:]):
            path.lineTo(at(ti, fi))
        p.setPen(QPen(TEXT, max(px * 0.15, 1.5)))
        p.setBrush(Qt.BrushStyle.NoBrush)
        p.drawPath(path)
    for e in d.get("pain_events") or ():
        x = at(float(e.get("t_s", 0.0)), 0).x()
        p.setPen(QPen(FAIL if e.get("kind") != "rebound" else QColor(255, 140, 0), max(px * 0.12, 1.5)))
        p.drawLine(QPointF(x, plot.top()), QPointF(x, plot.top() + px * 0.8))
    p.setPen(QPen(DIM, 1))
    p.drawRect(plot)
    ink.text(QRectF(plot.left(), plot.bottom(), plot.width(), px * 1.6), Qt.AlignmentFlag.AlignCenter,
             f"force (N) over {t_end:.0f} s", DIM, small)


def paint_debrief(p: QPainter, ink: Ink, rect: QRectF, d: dict, geo: MapGeometry) -> None:
    """Landscape: the map left, the force and the checklist right; portrait (a rotated
    back-projection): the map and its legend above, the force and the checklist below."""
    w, h = rect.width(), rect.height()
    portrait = w < h
    px = min(h, w * 0.625) * 0.032  # base text size
    lines = debrief_lines(d)
    bands = Bands.from_dict(d["bands"]) if d.get("bands") else None
    head = QRectF(rect.left() + px, rect.top(), w - 2 * px, px * 2.6)
    ink.text(head, Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, lines["title"], TEXT,
             ink.font("db-title", px * 1.5, True))
    ink.text(head, Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter, lines["score"], TEXT,
             ink.font("db-score", px * 1.6, True))
    top = head.bottom() + px * 0.4
    legend_font = ink.font("db-legend", px * 0.75, False)
    keys = ("light blue ring: light", "dark blue square: deep", "red dashes: tender",
            "dots: pain on pressing", "diamonds: pain on release", "purple: pain felt elsewhere (Rovsing)")
    legend = tuple("   ".join(keys[i:i + 2]) for i in range(0, len(keys), 2))  # fits under the map
    if portrait:
        geo.fit(QRectF(rect.left() + px, top, w * 0.58, h * 0.36))
        box = QRectF(geo.rect.right() + px, geo.rect.top(), rect.right() - geo.rect.right() - 2 * px, geo.rect.height())
        ink.text(box, Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter | Qt.TextFlag.TextWordWrap,
                 "\n\n".join(t.replace("   ", "\n")
                                                                                  for t in legend), DIM, legend_font)
        below = geo.rect.bottom() + px
        force = QRectF(rect.left() + px, below, w - 2 * px, h * 0.16)
        column = QRectF(force.left(), force.bottom() + px, force.width(), rect.bottom() - force.bottom() - px)
    else:
        body = QRectF(rect.left(), top, w, rect.bottom() - top)
        geo.fit(QRectF(body.left() + px, body.top(), body.width() * 0.36, body.height() * 0.78))
        y = geo.rect.bottom() + px * 0.4
        for text in legend:
            ink.text(QRectF(geo.rect.left() - px, y, geo.rect.width() + 2 * px, px * 1.4),
                     Qt.AlignmentFlag.AlignCenter, text, DIM,
                     legend_font)
            y += px * 1.4
        right = QRectF(body.left() + body.width() * 0.42, body.top(), body.width() * 0.56, body.height())
        force = QRectF(right.left(), right.top(), right.width(), right.height() * 0.28)
        column = QRectF(right.left(), right.top() + right.height() * 0.31, right.width(), right.height() * 0.69)
    paint_map(p, geo, map_view_of(d, geo.abdomen.to_body, geo.abdomen.region_centre_uv),
              ink.font("db-map", px * 0.55, False))
    paint_force(p, ink, force, d, bands, px)
    # Long tips (every region missed) must not run off the screen: measure, then shrink to fit.
    size = px
    for _ in range(4):
        needed = _checklist(Ink(None, ink.font), column, d, lines, size)
        if needed <= column.height():
            break
        size *= max(column.height() / needed, 0.6)
    _checklist(ink, column, d, lines, size)


def _checklist(ink: Ink, box: QRectF, d: dict, lines: dict[str, str], px: float) -> float:
    """The numbers and the checklist with ticks, crosses and tips; returns the height used."""
    y = box.top()
    small = ink.font(f"db-small{px:.0f}", px * 0.85, False)
    for key in ("coverage", "force", "pain", "answer", "tender", "time"):
        if not lines.get(key):
            continue
        ink.text(QRectF(box.left(), y, box.width(), px * 1.3),
                 Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, lines[key], DIM, small)
        y += px * 1.3
    y += px * 0.4
    row_font, tip_font = ink.font(f"db-row{px:.0f}", px, True), ink.font(f"db-tip{px:.0f}", px * 0.8, False)
    mark_font = ink.font(f"db-mark{px:.0f}", px * 1.2, True)
    for item in d.get("checklist") or ():
        ok = bool(item.get("passed"))
        ink.text(QRectF(box.left(), y, px * 1.6, px * 1.5), Qt.AlignmentFlag.AlignCenter, "\u2714" if ok else "\u2718",
                 PASS if ok else FAIL, mark_font)
        ink.text(QRectF(box.left() + px * 1.9, y, box.width() - px * 1.9, px * 1.5),
                 Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter,
                 str(item.get("item", "")) + (" (critical: fails the exam)" if item.get("critical") and not ok else ""),
                 TEXT, row_font)
        y += px * 1.5
        tip = str(item.get("tip") or "")
        if not ok and tip:
            tip_box = QRectF(box.left() + px * 1.9, y, box.width() - px * 1.9, 10_000)
            flags = Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop | Qt.TextFlag.TextWordWrap
            height = QFontMetricsF(tip_font).boundingRect(tip_box, flags, tip).height()
            ink.text(QRectF(tip_box.left(), y, tip_box.width(), height), flags, tip, DIM, tip_font)
            y += height + px * 0.2
    return y - box.top()
