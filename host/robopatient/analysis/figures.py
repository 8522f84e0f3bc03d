"""The report's figures, drawn with matplotlib's object API on the Agg canvas.

No pyplot: Figure objects need no display, no global state, and are garbage-collected like
any object (pyplot keeps every figure alive until closed).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from robopatient.analysis import stats
from robopatient.analysis.measures import AnalysedTrial
from robopatient.analysis.summary import Summary

VOICE_COLOURS = {"male": "tab:blue", "female": "tab:red"}
CHOICE_COLOURS = {"agree": "tab:green", "disagree": "tab:orange", "none": "0.6"}
DPI = 100


def _colour(voice: str, voices: list[str]) -> str:
    return VOICE_COLOURS.get(voice, f"C{voices.index(voice) + 2}")


def canvas(width: float, height: float, ncols: int = 1, nrows: int = 1):
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=False).ravel()


def _values(records: list[AnalysedTrial], name: str) -> np.ndarray:
    v = np.array([getattr(r, name) for r in records], dtype=float)
    return v[np.isfinite(v)]


def rates_figure(s: Summary) -> Figure:
    rows = [r for r in s.session_rows if not r["pilot"]]
    fig, (ax, ax2) = canvas(11, 0.35 * len(rows) + 1.6, ncols=2)
    y = np.arange(len(rows))
    left = np.zeros(len(rows))
    for key, label, colour in (("agree_rate", "Agree", CHOICE_COLOURS["agree"]),
                               ("disagree_rate", "Disagree", CHOICE_COLOURS["disagree"]),
                               ("no_answer_rate", "no answer", CHOICE_COLOURS["none"])):
        width = np.array([r[key] for r in rows])
        ax.barh(y, width, left=left, color=colour, label=label)
        left += width
    ax.set_yticks(y, [r["session"] for r in rows])
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("fraction of the session's trials")
    ax.set_title("Answers per session")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=3, fontsize="small")
    w = s.config.analysis.window_trials
    for i, r in enumerate(rows):
        ax2.plot([r["first_agree_rate_answered"], r["last_agree_rate_answered"]], [i, i],
                 color="0.7", zorder=1)
    ax2.scatter([r["first_agree_rate_answered"] for r in rows], y, color="0.4",
                label=f"first {w}", zorder=2)
    ax2.scatter([r["last_agree_rate_answered"] for r in rows], y, color="tab:green",
                label=f"last {w}", zorder=2)
    ax2.set_yticks(y, [f"{r['session']}  p={r['fisher_p']:.2f}" for r in rows])
    ax2.invert_yaxis()
    ax2.set_xlim(0, 1)
    ax2.set_xlabel("Agree rate among answered trials")
    ax2.set_title(f"First vs last {w} trials (Fisher exact p)")
    ax2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=2, fontsize="small")
    return fig


def _grouped_boxes(ax, s: Summary, records: list[AnalysedTrial], name: str, ylabel: str,
                   show_targets: bool) -> None:
    targets = sorted({r.target_n for r in s.main})
    n = len(s.voices)
    width = 0.8 / n
    for k, voice in enumerate(s.voices):
        data = [_values([r for r in records if r.voice == voice and r.target_n == t], name)
                for t in targets]
        pos = np.arange(len(targets)) + (k - (n - 1) / 2) * width
        keep = [i for i, d in enumerate(data) if d.size]
        if keep:
            bp = ax.boxplot([data[i] for i in keep], positions=pos[keep], widths=width * 0.9,
                            patch_artist=True, manage_ticks=False)
            for box in bp["boxes"]:
                box.set(facecolor=_colour(voice, s.voices), alpha=0.6)
        ax.plot([], [], color=_colour(voice, s.voices), lw=6, alpha=0.6, label=voice)
    if show_targets:
        for i, t in enumerate(targets):
            ax.hlines(t, i - 0.45, i + 0.45, colors="k", linestyles="dashed", lw=1)
        ax.plot([], [], "k--", lw=1, label="target")
    ax.set_xticks(np.arange(len(targets)), [f"{t:g} N" for t in targets])
    ax.set_xlabel("target force")
    ax.set_ylabel(ylabel)


def max_force_figure(s: Summary) -> Figure:
    fig, (a1, a2) = canvas(11, 4.5, ncols=2)
    _grouped_boxes(a1, s, s.main, "max_force_n", "maximum force of the trial (N)", True)
    a1.set_title("Maximum force by target and voice, all main trials")
    _grouped_boxes(a2, s, s.last_window(), "max_force_n", "maximum force of the trial (N)", True)
    a2.set_title(f"Last {s.config.analysis.window_trials} trials of each session")
    fig.legend(*a1.get_legend_handles_labels(), loc="outside upper center", ncols=3)
    return fig


def trigger_figure(s: Summary) -> Figure:
    fig, (a1, a2) = canvas(11, 4.2, ncols=2)
    every = _values(s.main, "trigger_time_s")
    bins = np.linspace(0, max(every.max(), 0.1), 31) if every.size else 10
    for voice in s.voices:
        v = _values(s.of_voice(voice), "trigger_time_s")
        a1.hist(v, bins=bins, histtype="step", lw=2, color=_colour(voice, s.voices),
                label=f"{voice} (median {np.median(v):.2f} s)" if v.size else voice)
    if every.size:
        a1.axvline(np.median(every), color="k", ls="--", lw=1,
                   label=f"all: median {np.median(every):.2f} s")
    a1.set_xlabel("time from trace start to the first sample >= target (s)")
    a1.set_ylabel("trials")
    a1.set_title("Sound trigger time")
    a1.legend(fontsize="small")
    _grouped_boxes(a2, s, s.main, "trigger_time_s", "trigger time (s)", False)
    a2.set_title("Trigger time by target and voice")
    fig.legend(*a2.get_legend_handles_labels(), loc="outside upper center", ncols=3)
    return fig


def resting_figure(s: Summary) -> Figure:
    ids = [x.id for x in s.sessions]
    fig, (ax,) = canvas(11, 4.0)
    rng = np.random.default_rng(0)  # fixed jitter: the same data give the same picture
    top = 0.0
    for i, sid in enumerate(ids):
        v = _values([r for r in s.records if r.session == sid], "resting_n")
        ax.scatter(i + rng.uniform(-0.25, 0.25, v.size), v, s=12, alpha=0.8, color="tab:purple")
        top = max(top, v.max(initial=0.0))
    floor = s.config.signal.floor_n
    ax.axhline(floor, color="k", lw=1, label=f"floor {floor:g} N")
    ax.axhline(floor + s.config.analysis.floor_tolerance_n, color="k", ls="--", lw=1,
               label="warning level")
    ax.set_yscale("symlog", linthresh=2.0)  # linear near the floor, log for contact forces
    ax.set_ylim(0, 1.5 * max(top, floor + 2 * s.config.analysis.floor_tolerance_n))
    ax.set_xticks(np.arange(len(ids)), ids, rotation=60, ha="right", fontsize="small")
    ax.set_ylabel("resting level: median of the first "
                  f"{s.config.analysis.rest_window_s:g} s (N)")
    ax.set_title("Force before contact (a bad tare shows as a whole session above the floor)")
    ax.legend(fontsize="small")
    return fig


def actions_figure(s: Summary) -> Figure:
    amps, pitches = s.config.learning.amplitudes, s.config.learning.pitches
    fig, axes = canvas(13, 4.0, ncols=3)
    n = len(s.voices)
    for ax, kind, levels in ((axes[0], "amplitude", amps), (axes[1], "pitch", pitches)):
        for k, voice in enumerate(s.voices):
            counts, _ = stats.level_counts([getattr(r, kind) for r in s.of_voice(voice)], levels)
            ax.bar(np.arange(len(levels)) + (k - (n - 1) / 2) * 0.8 / n, counts, 0.8 / n,
                   color=_colour(voice, s.voices), alpha=0.7, label=voice)
        ax.set_xticks(np.arange(len(levels)), [f"{lv:.3g}" for lv in levels])
        ax.set_xlabel(kind)
        ax.set_ylabel("trials")
        ax.set_title(f"{kind.capitalize()} chosen")
        ax.legend(fontsize="small")
    combo = np.zeros((len(amps), len(pitches)), dtype=int)
    for r in s.main:
        ia, ip = stats.level_index(r.amplitude, amps), stats.level_index(r.pitch, pitches)
        if ia is not None and ip is not None:
            combo[ia, ip] += 1
    im = axes[2].imshow(combo, cmap="viridis", origin="lower")
    for (i, j), c in np.ndenumerate(combo):
        axes[2].text(j, i, str(c), ha="center", va="center", color="w", fontsize="small")
    axes[2].set_xticks(np.arange(len(pitches)), [f"{p:.3g}" for p in pitches])
    axes[2].set_yticks(np.arange(len(amps)), [f"{a:.3g}" for a in amps])
    axes[2].set_xlabel("pitch")
    axes[2].set_ylabel("amplitude")
    axes[2].set_title("Amplitude x pitch (all main trials)")
    fig.colorbar(im, ax=axes[2], label="trials")
    return fig


def learning_figure(s: Summary) -> Figure:
    fig, axes = canvas(5.5 * max(len(s.voices), 1), 4.2, ncols=max(len(s.voices), 1))
    for ax, voice in zip(axes, s.voices):
        for sess in s.sessions:
            if sess.voice == voice and sess.id in s.curves:
                curve = s.curves[sess.id]
                ax.plot(np.arange(1, curve.size + 1), curve, label=sess.participant)
        ax.set_ylim(0, 1)
        ax.set_xlabel("trial")
        ax.set_ylabel("cumulative P(Agree | answered)")
        ax.set_title(f"Learning curves, {voice} voice")
        ax.legend(fontsize="small", ncols=2)
    return fig


def modes_figure(s: Summary) -> Figure:
    targets = sorted({r.target_n for r in s.main})
    fig, axes = canvas(11, 7.5, ncols=2, nrows=2)
    rng = np.random.default_rng(1)
    for row, (kind, levels) in enumerate((("amplitude", s.config.learning.amplitudes),
                                          ("pitch", s.config.learning.pitches))):
        for col, voice in enumerate(s.voices[:2]):
            ax = axes[row * 2 + col]
            for m in s.mode_rows:
                if m["voice"] != voice:
                    continue
                xi = targets.index(m["target_n"])
                ys = m[f"{kind}_modes"]
                if m["session"].startswith("all "):
                    ax.scatter([xi] * len(ys), ys, marker="_", s=900, color="k", zorder=3)
                else:
                    ax.scatter(xi + rng.uniform(-0.2, 0.2, len(ys)), ys, s=25, alpha=0.7,
                               color=_colour(voice, s.voices), zorder=2)
            ax.scatter([], [], s=25, color=_colour(voice, s.voices), label="one participant")
            ax.scatter([], [], marker="_", s=200, color="k", label="pooled")
            if kind == "amplitude":
                ax.set_yscale("log")
            ax.set_yticks(levels, [f"{lv:.3g}" for lv in levels])
            ax.minorticks_off()
            ax.set_xticks(np.arange(len(targets)), [f"{t:g} N" for t in targets])
            ax.set_xlabel("target force")
            ax.set_ylabel(f"mode of {kind} among Agree")
            ax.set_title(f"{kind.capitalize()} mode, {voice} voice")
            ax.legend(fontsize="x-small")
    return fig


FIGURES: dict[str, tuple[str, Callable[[Summary], Figure]]] = {
    "rates": ("Answers per session and first vs last trials", rates_figure),
    "max_force": ("Maximum force by target and voice", max_force_figure),
    "trigger_time": ("Sound trigger time", trigger_figure),
    "resting_level": ("Resting level before contact", resting_figure),
    "actions": ("Actions: amplitude, pitch and their combinations", actions_figure),
    "learning_curves": ("Cumulative Agree probability per participant", learning_figure),
    "modes": ("Modes of amplitude and pitch among Agree answers", modes_figure),
}


def write_figures(s: Summary, folder: Path) -> dict[str, Path]:
    """Every figure as `<folder>/<name>.png`; {} when there are no main trials to plot."""
    if not s.main:
        return {}
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, (_, draw) in FIGURES.items():
        path = folder / f"{name}.png"
        draw(s).savefig(path)
        out[name] = path
    return out
