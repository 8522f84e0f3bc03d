"""The teaching exams' figures in the analysis report: scores by case, coverage, press forces by
band, each trainee's progress. Each PNG has a JSON table of the numbers it plots beside it
(`<name>.json`), so a figure can be checked against the debriefs it came from.

Input: `analysis.teaching.exam_details` (finished exams only; interrupted exams have no score).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from robopatient import files
from robopatient.analysis.figures import canvas
from robopatient.teaching.abdomen import REGION_TITLES, REGIONS
from robopatient.teaching.presses import BANDS

VERDICT_COLOURS = {"pass": "tab:green", "fail": "tab:red"}
BAND_COLOURS = {"light": "tab:green", "intermediate": "0.55", "deep": "tab:blue"}
MAX_TRAINEES = 12  # lines in the progress figure; the rest are in its table
MARKERS = "osD^vP*Xph<>"


def _cases(exams: list[dict]) -> list[str]:
    return sorted({e["case"] for e in exams})


def _common(exams: list[dict], key: str) -> tuple[Any, str]:
    """The most common value of `key` among the exams, and a note when they disagree."""
    counts = Counter(repr(e[key]) for e in exams)
    value = next(e[key] for e in exams if repr(e[key]) == counts.most_common(1)[0][0])
    n = counts.most_common(1)[0][1]
    return value, ("" if n == len(exams) else f" (those of {n} of {len(exams)} exams)")


def _case_ticks(ax, exams: list[dict], cases: list[str]) -> None:
    titles = {e["case"]: e["case_title"] for e in exams}
    ax.set_xticks(np.arange(len(cases)),
                  [f"{titles[c]}\n({c}, {_exams(sum(e['case'] == c for e in exams))})" for c in cases],
                  rotation=30, ha="right", fontsize="small")


def _exams(n: int) -> str:
    return f"{n} exam" + ("" if n == 1 else "s")


def _strip(ax, x: float, values, colours, rng: np.random.Generator, width: float = 0.25) -> None:
    ax.scatter(x + rng.uniform(-width, width, len(values)), values, s=22, c=colours, alpha=0.85,
               edgecolors="k", linewidths=0.4, zorder=3)


def scores(exams: list[dict]) -> tuple[Figure, dict]:
    cases = _cases(exams)
    mark, note = _common(exams, "pass_mark")
    fig, (ax,) = canvas(max(6.0, 1.1 * len(cases) + 3), 5.0)
    rng = np.random.default_rng(0)  # fixed jitter: the same exams, the same picture
    rows = []
    for i, case in enumerate(cases):
        mine = [e for e in exams if e["case"] == case]
        values = [e["score"] for e in mine]
        ax.boxplot([values], positions=[i], widths=0.6, manage_ticks=False, showfliers=False,
                   medianprops={"color": "k"})
        _strip(ax, i, values, [VERDICT_COLOURS.get(e["verdict"], "0.5") for e in mine], rng)
        rows.append({"case": case, "n": len(values), "median": float(np.median(values)),
                     "min": min(values), "max": max(values),
                     "passed": sum(e["verdict"] == "pass" for e in mine)})
    ax.axhline(mark, color="k", ls="--", lw=1)
    ax.set_ylim(-3, 103)
    _case_ticks(ax, exams, cases)
    ax.set_xlabel("case")
    ax.set_ylabel("exam score (0-100)")
    ax.set_title(f"Score by case ({_exams(len(exams))} finished)")
    fig.legend(handles=[Patch(facecolor="w", edgecolor="k", label="quartiles and median"),
                        Line2D([], [], marker="o", ls="", color=VERDICT_COLOURS["pass"], label="an exam passed"),
                        Line2D([], [], marker="o", ls="", color=VERDICT_COLOURS["fail"],
                               label="an exam failed (below the pass\nmark or a critical item missed)"),
                        Line2D([], [], color="k", ls="--", label=f"pass mark {mark:g}{note}")],
               fontsize="small", loc="outside right upper")
    table = {"pass_mark": mark, "cases": rows,
             "exams": [{k: e[k] for k in ("folder", "trainee", "case", "created", "score", "verdict")}
                       for e in exams]}
    return fig, table


def _region_map(ax, counts: dict[str, int], totals: dict[str, int], title: str):
    share = np.array([counts[r] / totals[r] if totals[r] else np.nan for r in REGIONS]).reshape(3, 3)
    im = ax.imshow(share * 100, cmap="Greens", vmin=0, vmax=100)
    for k, r in enumerate(REGIONS):
        i, j = divmod(k, 3)
        text = f"{counts[r]}/{totals[r]}" if totals[r] else "not\nappropriate"
        dark = totals[r] and counts[r] / totals[r] > 0.6
        name = REGION_TITLES[r].split(" (")[0]
        name = name.replace(" ", "\n", 1) if len(name) > 14 else name  # "Right\nhypochondrium" fits the cell
        ax.text(j, i, f"{name}\n{text}", ha="center", va="center", fontsize=7,
                color="w" if dark else "k")
    ax.set_xticks([0, 1, 2], ["patient's\nright", "midline", "patient's\nleft"], fontsize="small")
    ax.set_yticks([0, 1, 2], ["upper", "middle", "lower"], fontsize="small")
    ax.set_title(title, fontsize="medium")
    return im


def coverage(exams: list[dict]) -> tuple[Figure, dict]:
    cases = _cases(exams)
    fig, axes = canvas(max(13.0, 1.0 * len(cases) + 9), 5.2, ncols=3)
    ax = axes[0]
    rng = np.random.default_rng(1)
    per_exam = []
    for e in exams:
        deep_needed = set(e["deep_required"])
        per_exam.append({"folder": e["folder"], "trainee": e["trainee"], "case": e["case"],
                         "light": len(e["light"]) / len(REGIONS),
                         "deep": (len(deep_needed & set(e["deep"])) / len(deep_needed)) if deep_needed else None})
    for k, (band, dx) in enumerate((("light", -0.2), ("deep", 0.2))):
        for i, case in enumerate(cases):
            values = [r[band] for r in per_exam if r["case"] == case and r[band] is not None]
            if values:
                ax.boxplot([values], positions=[i + dx], widths=0.32, manage_ticks=False, showfliers=False,
                           patch_artist=True, boxprops={"facecolor": BAND_COLOURS[band], "alpha": 0.35},
                           medianprops={"color": "k"})
                _strip(ax, i + dx, values, [BAND_COLOURS[band]] * len(values), rng, 0.1)
    ax.set_ylim(-0.03, 1.03)
    _case_ticks(ax, exams, cases)
    ax.set_xlabel("case")
    ax.set_ylabel("fraction of regions examined")
    ax.set_title("Coverage per exam, by case")
    fig.legend(handles=[Patch(color=BAND_COLOURS["light"], alpha=0.5, label="light: of the 9 regions"),
                        Patch(color=BAND_COLOURS["deep"], alpha=0.5,
                              label="deep: of the regions where deep palpation is appropriate "
                                    "(not where light palpation hurt, nor in generalised peritonism)")],
               fontsize="small", loc="outside lower left", ncols=2)
    light = {r: sum(r in e["light"] for e in exams) for r in REGIONS}
    deep = {r: sum(r in e["deep"] and r in e["deep_required"] for e in exams) for r in REGIONS}
    deep_total = {r: sum(r in e["deep_required"] for e in exams) for r in REGIONS}
    _region_map(axes[1], light, dict.fromkeys(REGIONS, len(exams)),
                f"Examined lightly, in how many of {_exams(len(exams))}")
    im = _region_map(axes[2], deep, deep_total, "Examined deeply, of the exams where it was appropriate")
    fig.colorbar(im, ax=axes[1:], label="exams in which the region was examined (%)", shrink=0.8)
    fig.suptitle("Coverage: a region counts as examined by a press of that band held over it "
                 "(the map as you face the patient)")
    regions = [{"region": r, "light": light[r], "exams": len(exams), "deep": deep[r], "deep_appropriate": deep_total[r]}
               for r in REGIONS]
    return fig, {"exams": per_exam, "regions": regions}


def forces(exams: list[dict]) -> tuple[Figure, dict]:
    cases = _cases(exams)
    limits, note = _common(exams, "bands")
    peaks = {b: [p["peak_n"] for e in exams for p in e["presses"] if p["band"] == b] for b in BANDS}
    every = [v for vs in peaks.values() for v in vs]
    top = max(max(every, default=0.0), limits["safe_limit_n"]) * 1.08
    fig, (a1, a2) = canvas(max(13.0, 1.0 * len(cases) + 8), 5.2, ncols=2)
    bins = np.arange(0.0, top + 1.0, 1.0)
    a1.hist([peaks[b] for b in BANDS], bins=bins, stacked=True, color=[BAND_COLOURS[b] for b in BANDS],
            label=[f"{b} ({len(peaks[b])})" for b in BANDS])
    rng = np.random.default_rng(2)
    for i, case in enumerate(cases):
        for band in BANDS:
            values = [p["peak_n"] for e in exams if e["case"] == case for p in e["presses"] if p["band"] == band]
            _strip(a2, i, values, [BAND_COLOURS[band]] * len(values), rng, 0.3)
    lines = (("touch_min_n", "a press begins", ":"), ("light_max_n", "light: up to", "--"),
             ("deep_min_n", "deep: from", "-."), ("safe_limit_n", "safe limit", "-"))
    for key, what, style in lines:
        a1.axvline(limits[key], color="k", ls=style, lw=1, label=f"{what} {limits[key]:g} N")
        a2.axhline(limits[key], color="k", ls=style, lw=1)
        a2.text(len(cases) - 0.5, limits[key], f" {what} {limits[key]:g} N", fontsize="x-small", va="center")
    zones = ((limits["touch_min_n"], limits["light_max_n"], BAND_COLOURS["light"]),
             (limits["light_max_n"], limits["deep_min_n"], BAND_COLOURS["intermediate"]),
             (limits["deep_min_n"], limits["safe_limit_n"], BAND_COLOURS["deep"]),
             (limits["safe_limit_n"], top, "tab:red"))
    for lo, hi, colour in zones:
        a1.axvspan(lo, hi, color=colour, alpha=0.08, lw=0)
        a2.axhspan(lo, hi, color=colour, alpha=0.08, lw=0)
    a1.plot([], [], color="tab:red", alpha=0.3, lw=8, label="above the safe limit")
    a1.set_xlim(0, top)
    a1.set_xlabel("peak force of the press (N)")
    a1.set_ylabel("presses")
    a1.set_title(f"Peak force of {len(every)} presses in {_exams(len(exams))}, by band")
    a1.legend(fontsize="x-small", title=f"presses by band; band limits{note}", title_fontsize="x-small")
    a2.set_xlim(-0.5, len(cases) - 0.5)
    a2.set_ylim(0, top)
    _case_ticks(a2, exams, cases)
    a2.set_xlabel("case")
    a2.set_ylabel("peak force of the press (N)")
    a2.set_title("Peak force of each press, by case (colour: band)")
    table = {"limits_n": limits,
             "bands": {b: {"presses": len(v), "median_n": float(np.median(v)) if v else None,
                           "max_n": max(v, default=None)} for b, v in peaks.items()},
             "presses": [{"folder": e["folder"], "case": e["case"], **p} for e in exams for p in e["presses"]]}
    return fig, table


def progress(exams: list[dict]) -> tuple[Figure, dict]:
    trainees = sorted({e["trainee"] for e in exams})
    mine = {t: sorted((e for e in exams if e["trainee"] == t), key=lambda e: (e["created"], e["folder"]))
            for t in trainees}
    shown = sorted(trainees, key=lambda t: (-len(mine[t]), t))[:MAX_TRAINEES]
    cases = _cases(exams)
    mark, note = _common(exams, "pass_mark")
    longest = max(len(v) for v in mine.values())
    fig, (ax,) = canvas(max(7.0, 0.5 * longest + 5), 5.0)
    for k, t in enumerate(sorted(shown)):
        seq = mine[t]
        x = np.arange(1, len(seq) + 1) + (k - (len(shown) - 1) / 2) * min(0.06, 0.5 / len(shown))  # dodge
        colour = f"C{k % 10}"
        span = seq[0]["created"][:10] + ("" if seq[-1]["created"][:10] == seq[0]["created"][:10]
                                         else f" to {seq[-1]['created'][:10]}")
        ax.plot(x, [e["score"] for e in seq], color=colour, lw=1.5, label=f"{t} ({_exams(len(seq))}, {span})")
        for xi, e in zip(x, seq):
            ax.scatter(xi, e["score"], color=colour, marker=MARKERS[cases.index(e["case"]) % len(MARKERS)], s=40,
                       edgecolors="k", linewidths=0.4, zorder=3)
    ax.axhline(mark, color="k", ls="--", lw=1, label=f"pass mark {mark:g}{note}")
    ax.set_ylim(-3, 103)
    ax.set_xlim(0.5, longest + 0.5)
    ax.set_xticks(np.arange(1, longest + 1))
    ax.set_xlabel("the trainee's exam number (in the order taken)")
    ax.set_ylabel("exam score (0-100)")
    hidden = len(trainees) - len(shown)
    ax.set_title("Progress of each trainee" + (f" ({len(shown)} with the most exams; {hidden} more in the table)"
                                               if hidden else ""))
    fig.legend(*ax.get_legend_handles_labels(), fontsize="x-small", loc="outside right upper", title="trainee",
               title_fontsize="x-small")
    fig.legend(handles=[Line2D([], [], marker=MARKERS[i % len(MARKERS)], ls="", color="0.4", label=c)
                        for i, c in enumerate(cases)], fontsize="x-small", loc="outside right lower",
               title="case", title_fontsize="x-small")
    table = {"pass_mark": mark, "trainees": [
        {"trainee": t, "exams": [{"n": i + 1, "created": e["created"], "case": e["case"], "score": e["score"],
                                  "verdict": e["verdict"], "folder": e["folder"]} for i, e in enumerate(mine[t])]}
        for t in trainees]}
    return fig, table


FIGURES: dict[str, tuple[str, Callable[[list[dict]], tuple[Figure, dict]]]] = {
    "teaching_scores": ("Teaching exams: score by case", scores),
    "teaching_coverage": ("Teaching exams: coverage, light and deep", coverage),
    "teaching_forces": ("Teaching exams: peak force of the presses, by band", forces),
    "teaching_progress": ("Teaching exams: each trainee's progress", progress),
}


def write_figures(exams: list[dict], folder: Path) -> dict[str, Path]:
    """Every teaching figure as `<folder>/<name>.png` with `<name>.json` (the numbers it plots)
    beside it; {} without a finished exam."""
    if not exams:
        return {}
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, (_, draw) in FIGURES.items():
        fig, table = draw(exams)
        fig.savefig(folder / f"{name}.png")
        files.save(folder / f"{name}.json", (files.to_json(table, indent=1) + "\n").encode("utf-8"))
        out[name] = folder / f"{name}.png"
    return out
