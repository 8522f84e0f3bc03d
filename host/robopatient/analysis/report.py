"""The analysis report: an HTML page with PNG figures and CSV tables from a Summary (and the
teaching exams' per-trainee table, analysis.teaching).

DIR/report.html      the report (opens in any browser; figures are relative links)
DIR/figures/*.png    the figures (a teaching figure with the numbers it plots beside it, *.json)
DIR/tables/*.csv     every table of the report, and every trial with its measures
DIR/summary.json     the headline numbers (written by `robopatient analyze`, cli_analyze.py)
"""

from __future__ import annotations

import csv
import dataclasses
import html
import io
import math
from datetime import datetime
from pathlib import Path

from robopatient import __version__, files
from robopatient.analysis import figures, stats, teaching_figures
from robopatient.analysis.summary import Summary

# --------------------------------------------------------------------------- CSV


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return " ".join(_cell(x) for x in v)
    return "" if v is None else str(v)


def write_csv(path: Path, rows: list[dict]) -> None:
    """Atomically; a cell a spreadsheet would run as a formula (an id `=HYPERLINK(...)`) is
    written as text (files.csv_cell)."""
    columns = list(dict.fromkeys(k for r in rows for k in r)) or ["empty"]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow([files.csv_cell(c) for c in columns])
    w.writerows([files.csv_cell(_cell(r.get(c))) for c in columns] for r in rows)
    files.save(path, buf.getvalue().encode("utf-8"))


def _tables(s: Summary) -> dict[str, list[dict]]:
    return {
        "trials": [dataclasses.asdict(r) for r in s.records],
        "sessions": s.session_rows,
        "voices": s.voice_rows,
        "max_force": s.force_rows,
        "trigger_time": s.trigger_rows,
        "unreached": s.unreached,
        "actions": s.action_rows,
        "modes": s.mode_rows,
        "tests": [{**dataclasses.asdict(t), "q_bh": q, "assumptions": t.assumptions}
                  for t, q in zip(s.tests, s.q_values)],
        "warnings": [dataclasses.asdict(w) for w in s.warnings],
    }


# --------------------------------------------------------------------------- HTML

_CSS = """body{font-family:sans-serif;max-width:72em;margin:1em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:90%}
td,th{border:1px solid #ccc;padding:.2em .5em;text-align:right}
th{background:#f0f0f0}td.l,th.l{text-align:left}img{max-width:100%;border:1px solid #ddd}
.warn{color:#8a4b00}.small{font-size:85%;color:#555}"""


def _fmt(v, kind: str = "") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if kind == "%":
        return f"{v:.1%}"
    if kind == "p":
        return "< 0.001" if v < 0.001 else f"{v:.3f}"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v)
    return str(v)


def _table(rows: list[dict], columns: list[tuple[str, str, str]]) -> str:
    """columns: (key, header, format) where format is '', '%', 'p' or 'l' (left, text)."""
    head = "".join(f"<th class='{'l' if f == 'l' else ''}'>{html.escape(h)}</th>"
                   for _, h, f in columns)
    body = "".join(
        "<tr>" + "".join(f"<td class='{'l' if f == 'l' else ''}'>"
                         f"{html.escape(_fmt(r.get(k), f))}</td>" for k, _, f in columns) + "</tr>"
        for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _figure(name: str, paths: dict[str, Path]) -> str:
    if name not in paths:
        return ""
    title = (figures.FIGURES | teaching_figures.FIGURES)[name][0]
    return f"<p><img src='figures/{name}.png' alt='{html.escape(title)}'></p>"


_RATES = [("agree_rate", "Agree", "%"), ("disagree_rate", "Disagree", "%"),
          ("no_answer_rate", "no answer", "%"), ("agree_rate_answered", "Agree | answered", "%")]


def _teaching_html(teaching: dict, figure_paths: dict[str, Path]) -> str:
    shown = "".join(f"<h3>{html.escape(title.split(': ', 1)[1].capitalize())}</h3>" + _figure(name, figure_paths)
                    + f"<p class='small'>The numbers plotted: <a href='figures/{name}.json'>{name}.json</a>.</p>"
                    for name, (title, _) in teaching_figures.FIGURES.items() if name in figure_paths)
    return ("<h2>Teaching exams</h2>"
            f"<p class='small'>{len(teaching['exams'])} exams; tables "
            "<a href='tables/trainees.csv'>trainees.csv</a>, <a href='tables/exams.csv'>exams.csv</a>. "
            "Score 0-100 and coverage (fraction of the nine regions palpated lightly and deeply) "
            "from each exam's debrief; interrupted exams have none and are not in the figures.</p>"
            + shown
            + _table(teaching["trainees"], [("trainee", "trainee", "l"), ("exams", "exams", ""),
                                            ("finished", "finished", ""), ("interrupted", "interrupted", ""),
                                            ("cases", "cases", "l"), ("mean_score", "mean score", ""),
                                            ("best_score", "best", ""), ("last_score", "last", ""),
                                            ("mean_coverage", "mean coverage", "%"),
                                            ("correct", "tender region named", "")])
            + _table(teaching["exams"], [("created", "when", "l"), ("trainee", "trainee", "l"),
                                         ("case", "case", "l"), ("mode", "mode", "l"), ("status", "status", "l"),
                                         ("score", "score", ""), ("coverage", "coverage", "%"),
                                         ("correct", "named right", "l"), ("duration_s", "duration (s)", "")]))


def render_html(s: Summary, figure_paths: dict[str, Path], inputs: list[str], teaching: dict | None = None) -> str:
    w = s.config.analysis.window_trials
    floor = s.config.signal.floor_n
    warn_level = floor + s.config.analysis.floor_tolerance_n
    p = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
         f"<title>Robopatient analysis</title><style>{_CSS}</style></head><body>",
         "<h1>Robopatient analysis</h1>",
         f"<p class='small'>robopatient {__version__}, {datetime.now():%Y-%m-%d %H:%M}. Inputs: "
         f"{html.escape(', '.join(inputs))}. {sum(not x.pilot for x in s.sessions)} sessions "
         f"({len(s.main)} main trials) and {sum(x.pilot for x in s.sessions)} familiarisation "
         "sessions (listed and quality-checked, not counted in any statistic). Tables: "
         + ", ".join(f"<a href='tables/{n}.csv'>{n}.csv</a>" for n in _tables(s)) + ".</p>"]
    if not s.main:
        p.append("<p>No main trials: nothing to analyse.</p>")
    p.append("<h2>Findings</h2><ul>" + "".join(f"<li>{html.escape(f)}</li>" for f in s.findings)
             + "</ul>")
    p.append("<h2>Definitions</h2><ul>"
             "<li>Rates are over all main trials of a session (familiarisation excluded). "
             "No answer within the decision window is its own category, never a Disagree; "
             "'Agree | answered' leaves it out.</li>"
             "<li>Maximum force: the largest sample of the trial's whole trace. Reached: any "
             "sample at or above the target. Trigger time: time of the first such sample from "
             "the start of the trace (when the sound should play).</li>"
             f"<li>Resting level: the median force over the first "
             f"{s.config.analysis.rest_window_s:g} s of a trace; the processed signal is floored "
             f"at {floor:g} N, so a resting level above {warn_level:g} N "
             "means contact at the start of recording or a tare offset.</li>"
             f"<li>First/last: the first and the last {w} main trials of each session.</li>"
             "<li>Each p-value is shown with its Benjamini-Hochberg q over all tests of this "
             "report: with this many tests a few p &lt; 0.05 are expected by chance.</li></ul>")

    answers = [{"session": "all main trials", **s.pooled}] + [
        {"session": f"{r['voice']} voice", **r} for r in s.voice_rows]
    p.append("<h2>Answers</h2>" + _table(answers, [("session", "", "l"),
                                                   ("n_trials", "trials", ""), *_RATES]))
    p.append(_figure("rates", figure_paths))
    p.append(_table(s.session_rows, [("session", "session", "l"), ("n_trials", "trials", ""),
                                     *_RATES, ("window", "window", ""),
                                     ("first_agree_rate_answered", "first: Agree | answered", "%"),
                                     ("last_agree_rate_answered", "last: Agree | answered", "%"),
                                     ("fisher_p", "Fisher p", "p")]))
    p.append("<h3>Learning curves</h3>" + _figure("learning_curves", figure_paths)
             + "<p class='small'>Cumulative P(Agree | answered) after each trial.</p>")

    p.append("<h2>Force</h2>" + _figure("max_force", figure_paths))
    p.append(_table(s.force_rows, [("subset", "trials", "l"), ("voice", "voice", "l"),
                                   ("target_n", "target (N)", ""), ("n", "n", ""),
                                   ("mean", "mean max (N)", ""), ("median", "median max (N)", ""),
                                   ("sd", "sd", ""), ("q1", "q1", ""), ("q3", "q3", "")]))
    p.append("<h3>Trigger time</h3>" + _figure("trigger_time", figure_paths))
    p.append(_table(s.trigger_rows, [("voice", "voice", "l"), ("target_n", "target (N)", ""),
                                     ("n", "reached", ""), ("median", "median (s)", ""),
                                     ("mean", "mean (s)", ""), ("q1", "q1", ""),
                                     ("q3", "q3", ""), ("max", "max", "")]))
    n_pilot = sum(u["pilot"] for u in s.unreached)
    p.append(f"<h3>Trials that never reached the target ({len(s.unreached) - n_pilot} main, "
             f"{n_pilot} familiarisation)</h3>"
             + _table(s.unreached, [("session", "session", "l"), ("trial", "trial", ""),
                                    ("target_n", "target (N)", ""),
                                    ("max_force_n", "max force (N)", ""),
                                    ("choice", "answer", "l")]))
    p.append("<h3>Resting level before contact</h3>" + _figure("resting_level", figure_paths)
             + _table(s.session_rows, [("session", "session", "l"),
                                       ("median_resting_n", "median resting level (N)", ""),
                                       ("mean_max_force_n", "mean max (N)", ""),
                                       ("median_trigger_time_s", "median trigger (s)", ""),
                                       ("n_unreached", "never reached", "")]))

    p.append("<h2>Actions</h2>" + _figure("actions", figure_paths))
    p.append(_table([r for r in s.action_rows if r["kind"] != "amplitude x pitch"],
                    [("voices", "voices", "l"), ("kind", "action", "l"), ("level", "level", ""),
                     ("count", "trials", "")]))
    p.append("<h3>Modes among Agree answers</h3>" + _figure("modes", figure_paths))
    p.append(_table(s.mode_rows, [("session", "session", "l"), ("target_n", "target (N)", ""),
                                  ("n_agree", "Agree answers", ""),
                                  ("amplitude_modes", "amplitude mode(s)", "l"),
                                  ("pitch_modes", "pitch mode(s)", "l")]))

    p.append("<h2>Statistical tests</h2>")
    tests = [{"test": t.test, "question": t.question, "stat": f"{t.statistic_name} = "
              f"{_fmt(t.statistic)}", "p": t.p_value, "q": q, "n": t.n, "detail": t.detail}
             for t, q in zip(s.tests, s.q_values)]
    p.append(_table(tests, [("question", "question", "l"), ("test", "test", "l"),
                            ("stat", "statistic", "l"), ("p", "p", "p"), ("q", "q (BH)", "p"),
                            ("n", "n", ""), ("detail", "detail", "l")]))
    p.append("<h3>Tests used and their assumptions</h3><dl>" + "".join(
        f"<dt><b>{html.escape(name)}</b></dt><dd>{html.escape(stats.ASSUMPTIONS[name])}</dd>"
        for name in dict.fromkeys(t.test for t in s.tests)) + "</dl>")

    if teaching:
        p.append(_teaching_html(teaching, figure_paths))
    p.append(f"<h2>Data-quality warnings ({len(s.warnings)})</h2><ul>"
             + "".join(f"<li class='warn'>{html.escape(x.message)}</li>" for x in s.warnings)
             + "</ul></body></html>")
    return "\n".join(p)


def write_report(s: Summary, out: Path, inputs: list[str],
                 teaching: dict | None = None) -> tuple[Path, dict[str, Path]]:
    """Figures, CSV tables and report.html under `out`; the report's path and the figures' (by name)."""
    (out / "tables").mkdir(parents=True, exist_ok=True)
    figure_paths = figures.write_figures(s, out / "figures")
    if teaching:
        figure_paths |= teaching_figures.write_figures(teaching["details"], out / "figures")
    tables = _tables(s) | ({"trainees": teaching["trainees"], "exams": teaching["exams"]} if teaching else {})
    for name, rows in tables.items():
        write_csv(out / "tables" / f"{name}.csv", rows)
    report = out / "report.html"
    report.write_text(render_html(s, figure_paths, inputs, teaching), encoding="utf-8")
    return report, figure_paths
