"""`robopatient bench voices [BANK...] [--json] [--plot DIR]`: listening-proxy measures of voice banks.

For every track of every bank (default: the default voices, and the study's recordings when
``../shared`` is there, or ``$ROBOPATIENT_SHARED``): the measures of `measures` side by side per
voice, and each measure's range per bank. Then, on the first bank, each pitch mode against the
requested factor: the F0 ratio error (frame by frame, `measures.f0_ratio`), the duration ratio
and the formant shift (the spectral envelope's stretch factor, `measures.envelope_shift`, and
F1/F2 against the original at the same moment, `measures.formant_ratio`): the median over the
tracks and the track farthest from it; and the same on a steady 120 Hz vowel; and the time to
render every variant of the bank (the player's grid) in each mode, side by side. (A call
synthesised again at the shifted F0 is no reference for the formants: the synthesis's glottal
pulse scales with the period, so its source spectrum moves with F0.)
`--plot DIR` writes DIR/voices.png: every bank side by side (the default voices beside the study's
recordings), a spectrogram per track with its F0 contour, on one time, frequency and dB scale.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import files
from robopatient.audio import measures, synth
from robopatient.audio.bank import PAIN_LEVELS, BankError, VoiceBank, load_bank
from robopatient.audio.variants import PITCH_MODES, VariantGrid, render_grid, render_variant
from robopatient.verdicts import Target, attach, exit_status, judge, lines

PITCHES = (0.7, 0.9, 1.1, 1.3)
STUDY_SOUNDS = Path("assets") / "robopatient-ppo" / "sounds"
SHOWN = ("f0_median_hz", "f0_spread", "centroid_hz", "envelope_spread_db", "onset_s",
         "voiced_fraction", "jitter", "shimmer", "hnr_db", "rms_dbfs", "duration_s")


RENDER_BUDGET_S = 2.0  # every variant rendered at start (audio/variants.py)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("banks", nargs="*", help="bank folders (default: the default voices and the "
                                                  "study's recordings if ../shared is there)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", default="", metavar="DIR", help="write the spectrogram sheet (voices.png) here")
    parser.add_argument("--no-modes", action="store_true", help="skip the pitch-mode measurements")


def study_bank_path() -> Path | None:
    """The study's recordings in ../shared (of the working directory or of the repository)."""
    roots = [Path(os.environ["ROBOPATIENT_SHARED"])] if os.environ.get("ROBOPATIENT_SHARED") else []
    roots += [Path.cwd().parent / "shared", Path(__file__).resolve().parents[3].parent / "shared"]
    return next((r / STUDY_SOUNDS for r in roots if (r / STUDY_SOUNDS).is_dir()), None)


def graded_names(bank: VoiceBank, voice: str) -> dict[int, str]:
    return {bank.level_track(voice, lv): lv for lv in PAIN_LEVELS} if voice in bank.levels else {}


def bank_measures(bank: VoiceBank) -> dict[str, Any]:
    tracks: list[dict[str, Any]] = []
    for voice, ts in bank.voices.items():
        levels = graded_names(bank, voice)
        for i, t in enumerate(ts):
            tracks.append({"voice": voice, "track": i, "name": t.name, "level": levels.get(i, ""),
                           **measures.measure(t.samples, t.samplerate).as_dict()})
    ranges = {k: [min(t[k] for t in tracks), max(t[k] for t in tracks)] for k in SHOWN}
    return {"name": bank.name, "path": str(bank.path), "tracks": tracks, "ranges": ranges}


def steady_vowel(f0: float = 120.0) -> np.ndarray:
    """A steady male /a/ (F1 730, F2 1090 Hz) at `f0`, the reference for the formant measure."""
    base = next(c for c in synth.DEFAULT_CALLS if c.vowel == "ae" and c.voice == "male")
    call = dataclasses.replace(base, vowel="a", vowel_end="a", f0_start_hz=f0, f0_peak_hz=f0,
                               f0_end_hz=f0, tremor_depth=0.0, jitter=0.0, shimmer=0.0,
                               roughness=0.0, breath=0.05, decay_db=6.0, duration_s=1.0)
    return synth.synthesise(call).astype(np.float32)


def mode_errors(x: np.ndarray, fs: int, pitch: float, mode: str) -> dict[str, float]:
    """One track at one factor: F0 ratio / factor - 1, duration ratio, envelope shift, F1/F2 ratio
    to the original."""
    y = render_variant(x, fs, 1.0, pitch, fs, mode)  # type: ignore[arg-type]
    r1, r2 = measures.formant_ratio(x, y, fs)
    return {"f0_ratio_error": measures.f0_ratio(x, y, fs) / pitch - 1.0, "duration_ratio": len(y) / len(x),
            "envelope_shift": measures.envelope_shift(x, y, fs), "f1_ratio": r1, "f2_ratio": r2}


def pitch_modes(bank: VoiceBank) -> dict[str, Any]:
    fs = measures.ANALYSIS_RATE
    named = [(t.name, measures.to_analysis_rate(t.samples, t.samplerate).astype(np.float32))
             for ts in bank.voices.values() for t in ts]
    vowel = steady_vowel()
    out: dict[str, Any] = {}
    for pitch in PITCHES:
        for mode in PITCH_MODES:
            rows = [mode_errors(x, fs, pitch, mode) for _, x in named]
            med = {k: round(float(np.median([r[k] for r in rows])), 4) for k in rows[0]}
            # the track farthest from the median, per measure
            worst = {k: round(float(max((r[k] for r in rows), key=lambda v: abs(v - med[k]))), 4)
                     for k in rows[0]}
            ref = {k: round(v, 4) for k, v in mode_errors(vowel, fs, pitch, mode).items()}
            out[f"{mode} x{pitch}"] = {"bank_median": med, "bank_worst": worst, "steady_vowel": ref}
    return dict(sorted(out.items(), key=lambda kv: PITCH_MODES.index(kv[0].split(" ")[0])))


def render_times(bank: VoiceBank, rate: int = 48_000, rounds: int = 3) -> dict[str, float]:
    """Seconds to render every variant of every voice (the player's grid), per pitch mode: the
    median of `rounds`, the modes interleaved so a change of the machine's load hits all alike."""
    from robopatient.config import AudioConfig

    config = AudioConfig()
    times: dict[str, list[float]] = {m: [] for m in PITCH_MODES}
    for _ in range(rounds):
        for mode in PITCH_MODES:
            t0 = time.perf_counter()
            for ts in bank.voices.values():
                grid = VariantGrid(tuple(config.amplitudes), tuple(config.pitches), len(ts))
                render_grid([(t.samples, t.samplerate) for t in ts], grid, rate, mode)  # type: ignore[arg-type]
            times[mode].append(time.perf_counter() - t0)
    return {m: round(float(np.median(v)), 4) for m, v in times.items()}


SHEET_MAX_HZ = 5000.0  # the formants and the first harmonics; above, the sheet shows noise
SHEET_RANGE_DB = 80.0  # the colour scale: the loudest bin of the sheet down to 80 dB below it
NFFT, OVERLAP = 1024, 768  # 21 ms windows at 48 kHz, a 5 ms hop


def _spectrogram(y: np.ndarray, fs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Power spectral density in dB re full scale squared per Hz, its frequencies and times."""
    from matplotlib import mlab

    pxx, freqs, times = (np.asarray(a, dtype=float)
                         for a in mlab.specgram(y, NFFT=NFFT, Fs=fs, noverlap=OVERLAP, mode="psd"))
    keep = freqs <= SHEET_MAX_HZ
    return 10.0 * np.log10(np.maximum(pxx[keep], 1e-20)), freqs[keep], times


def voices_sheet(banks: list[tuple[str, VoiceBank]]):
    """One matplotlib Figure: a row per voice, the banks side by side (a column per track), every
    panel on the same time and frequency axes and the same dB colour scale (one colour bar), so
    the banks compare at a glance. `banks`: (heading, bank). The Agg canvas, no pyplot (no display)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    fs = measures.ANALYSIS_RATE
    drawn = {}
    for k, (_, bank) in enumerate(banks):
        for voice, ts in bank.voices.items():
            for i, t in enumerate(ts):
                y = measures.to_analysis_rate(t.samples, t.samplerate)
                drawn[(k, voice, i)] = (_spectrogram(y, fs), measures.f0_track(y, fs)[:2])
    top = np.ceil(max(float(s[0].max()) for s, _ in drawn.values()) / 10) * 10
    norm = Normalize(vmin=top - SHEET_RANGE_DB, vmax=top)
    longest = max(len(t.samples) / t.samplerate for _, b in banks for ts in b.voices.values() for t in ts)
    voices = list(dict.fromkeys(v for _, b in banks for v in b.voices))  # one row per voice, same order
    widths = [max(len(ts) for ts in b.voices.values()) for _, b in banks]
    fig = Figure(figsize=(2.1 * sum(widths) + 1.6, 1.9 * len(voices) + 1.0), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    *subs, key = fig.subfigures(1, len(banks) + 1, width_ratios=[*widths, 0.6], squeeze=False)[0]
    image = None
    for k, (sub, (heading, bank)) in enumerate(zip(subs, banks)):
        sub.suptitle(heading, fontsize=11, fontweight="bold")
        axes = sub.subplots(len(voices), widths[k], squeeze=False, sharex=True, sharey=True)
        for row, voice in enumerate(voices):
            ts = bank.voices.get(voice, [])
            levels = graded_names(bank, voice)
            for col in range(widths[k]):
                ax = axes[row][col]
                if col >= len(ts):
                    ax.set_visible(False)
                    continue
                (db, freqs, times), (f0_t, f0) = drawn[(k, voice, col)]
                image = ax.pcolormesh(times, freqs, db, norm=norm, cmap="magma", shading="auto", rasterized=True)
                ax.plot(f0_t, f0, color="cyan", lw=1.4)
                ax.set_xlim(0, longest)
                ax.set_ylim(0, SHEET_MAX_HZ)
                level = levels.get(col, "")
                ax.set_title(f"{col + 1}: {ts[col].name}" + (f" ({level})" if level not in ts[col].name else ""),
                             fontsize=8)
                ax.tick_params(labelsize=7)
                if col == 0:
                    ax.set_ylabel(f"{voice}: frequency (Hz)", fontsize=8)
                if row == len(voices) - 1:
                    ax.set_xlabel("time (s)", fontsize=8)
    if image is not None:
        key.colorbar(image, cax=key.add_axes((0.1, 0.15, 0.15, 0.7)),
                     label="power spectral density (dB re full scale$^2$/Hz)")
    fig.suptitle(f"Spectrograms (0-{SHEET_MAX_HZ / 1000:g} kHz) with the F0 contour (cyan); the same time, "
                 "frequency and colour scale on every panel (white: after the track's end)", fontsize=10)
    return fig


def plot_sheet(banks: list[tuple[str, VoiceBank]], folder: Path) -> Path:
    """The banks side by side on one sheet, `<folder>/voices.png`."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "voices.png"
    voices_sheet(banks).savefig(path)
    return path


def bank_heading(bank: VoiceBank, given: str | None, study: Path | None) -> str:
    if given is None:
        return f"default voices: {bank.name}"
    if study is not None and Path(given) == study:
        return f"study recordings: {STUDY_SOUNDS.as_posix()}"
    return f"{bank.name} ({bank.path})"


def print_tables(banks: list[dict[str, Any]]) -> None:
    voices = list(dict.fromkeys(t["voice"] for b in banks for t in b["tracks"]))
    for voice in voices:
        cols = [(b["name"], t) for b in banks for t in b["tracks"] if t["voice"] == voice]
        print(f"\n== voice {voice}: " + " | ".join(f"{n}" for n in dict.fromkeys(n for n, _ in cols)))
        print(f"{'':20s}" + "".join(f"{(t['level'] or t['name'])[:11]:>12s}" for _, t in cols))
        for key in SHOWN:
            print(f"{key:20s}" + "".join(f"{t[key]:12.3f}" for _, t in cols))
    print("\n== ranges per bank")
    print(f"{'':20s}" + "".join(f"{b['name'][:23]:>24s}" for b in banks))
    for key in SHOWN:
        print(f"{key:20s}" + "".join(f"{b['ranges'][key][0]:11.3f}-{b['ranges'][key][1]:<12.3f}"
                                     for b in banks))


def run(args: argparse.Namespace) -> int:
    paths: list[str | None] = list(args.banks) or [None]
    study = None if args.banks else study_bank_path()
    if study is not None:
        paths.append(str(study))
    try:
        banks = [load_bank(p) for p in paths]
    except BankError as exc:
        print(f"robopatient bench voices: {exc}", file=sys.stderr)
        return 2
    result: dict[str, Any] = {"banks": [bank_measures(b) for b in banks]}
    if not args.no_modes:
        result["pitch_modes"] = pitch_modes(banks[0])
        result["pitch_modes_bank"] = banks[0].name
        result["render_all_s"] = render_times(banks[0])
    if args.plot:
        headings = [bank_heading(b, p, study) for b, p in zip(banks, paths)]
        result["plots"] = [str(plot_sheet(list(zip(headings, banks)), Path(args.plot)))]
    render = {f"render_all_s_{m}": t for m, t in result.get("render_all_s", {}).items()}
    verdicts = judge(render, [Target(k, "<=", RENDER_BUDGET_S, "s", "the player renders every variant at start "
                                     "within 2 s (audio/variants.py)") for k in render])
    attach(result, verdicts)
    if args.json:
        print(files.to_json(result))
        return exit_status(verdicts, args)
    print_tables(result["banks"])
    if "pitch_modes" in result:
        print(f"\n== pitch modes on {result['pitch_modes_bank']}: median over its tracks "
              "[the track farthest from it] (steady 120 Hz vowel)")
        keys = ("f0_ratio_error", "duration_ratio", "envelope_shift", "f1_ratio", "f2_ratio")
        print(f"{'':24s}" + "".join(f"{k:>24s}" for k in keys))
        for name, r in result["pitch_modes"].items():
            m, w, v = r["bank_median"], r["bank_worst"], r["steady_vowel"]
            print(f"{name:24s}" + "".join(f"{m[k]:7.3f} [{w[k]:6.3f}] ({v[k]:6.3f})" for k in keys))
    if "render_all_s" in result:
        print(f"\n== rendering every variant of {result['pitch_modes_bank']} (s, median of 3): "
              + ", ".join(f"{m} {t:.3f}" for m, t in result["render_all_s"].items()))
    for p in result.get("plots", []):
        print(f"wrote {p}")
    print("\n".join(["", *lines(verdicts)]))
    return exit_status(verdicts, args)
