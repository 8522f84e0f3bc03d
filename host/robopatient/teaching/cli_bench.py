"""`robopatient bench teach`: frame -> pain -> sound call latency, and the pain model's throughput.

Latency: the real exam engine (pipeline, pain model, level tracker, silent player) is fed one
frame per iteration from an in-memory source (newtons at a tender site, presses that cross the
pain levels again and again: refractory 0). For each sound, the time from the source handing
over the frame to `player.trigger` being called (its own monotonic stamp). Measured side by
side in the same run: the study pipeline alone on the same one-frame blocks, and the ratio.

Throughput: `PainModel.process` on blocks of `--block` frames (a replay, the debrief) and on
one-frame blocks (a live 80 Hz-1 kHz stream), frames per second, median of repeats.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import tempfile
import time
from typing import Any

import numpy as np

from robopatient import files
from robopatient.blocks import LinkEvent, LinkState, RawBlock, Units
from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.errors import InputError
from robopatient.sources.base import Source
from robopatient.verdicts import Target, attach, exit_status, judge, lines

JUDGED = [
    Target("frame_to_sound_call_ms_median", "<", 1.0, "ms",
           "judgement call: the sound call adds under 1 ms to a frame, far inside one 80 Hz board period"),
    *(Target(f"pain_frames_per_s_block_{case}", ">=", 100_000, "frames/s",
             "judgement call: a 10-minute 1 kHz exam (600,000 frames) re-scored in seconds for the debrief")
      for case in ("appendicitis", "peritonitis")),
]


COHORT_JUDGED = [
    Target("auc_trainee", ">=", 0.95, "", "the score separates the simulated experts from the novices (per trainee, "
           "mean over the cases); published simulator tests could not (AbSim, Jucheng: BMC Med Educ 2023)"),
    Target("cronbach_alpha", ">=", 0.7, "", "the checklist items measure one skill: 0.7 is the usual floor for an "
           "assessment (Nunnally); the published simulators reached 0.35 and -0.41"),
    Target("cohort_minutes", "<", 5.0, "min", "judgement call: 200 + 200 trainees x every case re-run in a coffee "
           "break when a setting changes"),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--cohort", help="a `teach cohort` folder: report its psychometrics instead (pass rates, "
                                         "AUC, Cronbach's alpha, each item's discrimination)")
    parser.add_argument("--presses", type=int, default=30, help="presses through the levels (default 30)")
    parser.add_argument("--block", type=int, default=100_000, help="frames per block for the throughput")
    parser.add_argument("--repeats", type=int, default=7, help="throughput runs; the median is reported")


class FrameSource(Source):
    """Pre-made per-cell newtons, one frame per read; notes when each frame was handed over."""

    name = "bench"
    units = Units.NEWTONS

    def __init__(self, t: np.ndarray, cells: np.ndarray):
        super().__init__()
        self.t, self.cells, self.i = t, cells, 0
        self.t_handed = float("nan")

    def start(self) -> None:
        self._event(LinkEvent(time.monotonic(), LinkState.CONNECTED, "bench"))

    def close(self) -> None:
        pass

    def read(self, timeout: float | None = 0.1) -> RawBlock | None:
        i = self.i
        if i >= len(self.t):
            return None
        self.i += 1
        block = RawBlock(np.array([i]), self.t[i:i + 1], np.zeros(1), self.cells[i:i + 1], np.zeros((1, 4), np.uint8),
                         np.full(1, np.nan))
        self.t_handed = time.monotonic()
        return block


def _press_frames(config: Config, presses: int, rate_hz: float = 1000.0):
    from robopatient.sources.emulator.profiles import cell_weights
    from robopatient.teaching.abdomen import AbdomenMap
    amap = AbdomenMap.from_config(config.teaching.abdomen)
    x, y = amap.body_mm_to_plate(-60.0, 53.0)  # McBurney's point of the shipped appendicitis case
    # released slowly (100 N/s): level sounds, not rebounds, which would keep the levels latched
    one = np.concatenate([np.linspace(0, 30, 150), np.full(50, 30.0), np.linspace(30, 0, 300), np.zeros(50)])
    total = np.tile(one, presses)
    t = np.arange(len(total)) / rate_hz
    return t, np.outer(total, cell_weights((x, y), config.plate.cell_positions_mm))


def measure_latency(presses: int) -> dict[str, Any]:
    from robopatient.signal import make_pipeline
    from robopatient.teaching.cases import shipped_cases
    from robopatient.teaching.create import new_exam

    base = Config()
    config = dataclasses.replace(base, teaching=dataclasses.replace(base.teaching, refractory_s=0.0,
                                                                    max_duration_s=7200.0))
    t, cells = _press_frames(config, presses)
    source = FrameSource(t, cells)
    source.start()
    latencies = []
    with tempfile.TemporaryDirectory() as tmp:
        engine = new_exam(config, source, shipped_cases()["appendicitis"], data_dir=tmp, clock=VirtualClock())
        engine.begin()
        n = 0
        while source.i < len(t) and engine.step():
            if len(engine.triggers) > n:  # read the stamp now: Trigger objects are recycled
                latencies.append(engine.triggers[-1].t_trigger - source.t_handed)
                n = len(engine.triggers)
        engine.abort()
        engine.step()
        engine.close()
    pipe_s = []
    pipeline = make_pipeline(config, source)
    for i in range(min(len(t), 5_000)):
        raw = RawBlock(np.array([i]), t[i:i + 1], np.zeros(1), cells[i:i + 1], np.zeros((1, 4), np.uint8),
                       np.full(1, np.nan))
        t0 = time.perf_counter()
        pipeline.process(raw)
        pipe_s.append(time.perf_counter() - t0)
    lat = np.asarray(latencies) * 1e3
    pipe_ms = float(np.median(pipe_s) * 1e3)
    return {"sounds": len(lat), "frame_to_sound_call_ms_median": float(np.median(lat)),
            "frame_to_sound_call_ms_p90": float(np.percentile(lat, 90)),
            "frame_to_sound_call_ms_max": float(lat.max()),
            "pipeline_only_ms_median": pipe_ms,
            "sound_call_vs_pipeline_ratio": float(np.median(lat) / pipe_ms)}


def measure_throughput(block: int, repeats: int) -> dict[str, Any]:
    from robopatient.teaching.cases import shipped_cases
    from robopatient.teaching.pain import PainModel
    rng = np.random.default_rng(0)
    t = np.arange(block) * 1e-3
    force = rng.uniform(0, 40, block)
    cop = rng.uniform(-100, 100, (block, 2))
    dfdt = rng.normal(0, 50, block)
    out = {}
    for name in ("appendicitis", "peritonitis"):
        model = PainModel(shipped_cases()[name])
        rates = []
        for _ in range(repeats):
            model.reset()
            t0 = time.perf_counter()
            model.process(t, force, cop, dfdt)
            rates.append(block / (time.perf_counter() - t0))
        single = []
        n1 = min(block, 5000)
        for _ in range(3):
            t0 = time.perf_counter()
            for i in range(n1):
                model.process(t[i:i + 1], force[i:i + 1], cop[i:i + 1], dfdt[i:i + 1])
            single.append(n1 / (time.perf_counter() - t0))
        out[f"pain_frames_per_s_block_{name}"] = float(statistics.median(rates))
        out[f"pain_frames_per_s_single_{name}"] = float(statistics.median(single))
    out["block_frames"] = block
    return out


def _cohort_row(row: Any, path: Any) -> dict[str, Any]:
    """One exam of exams.jsonl as `teach cohort` writes it (what the psychometrics read), or InputError."""
    def text(v: Any) -> bool:
        return isinstance(v, str)

    def item(i: Any) -> bool:
        credit = i.get("credit") if isinstance(i, dict) else None
        return (isinstance(i, dict) and text(i.get("id")) and isinstance(i.get("passed"), bool)
                and isinstance(credit, (int, float)) and not isinstance(credit, bool) and math.isfinite(credit))
    ok = (isinstance(row, dict) and all(text(row.get(k)) for k in ("trainee", "group", "case", "verdict"))
          and isinstance(row.get("score"), (int, float)) and not isinstance(row.get("score"), bool)
          and math.isfinite(row["score"]) and isinstance(row.get("checklist"), list)
          and all(item(i) for i in row["checklist"]))
    if not ok:
        raise InputError(path, "not an exam of a cohort (trainee, group, case, verdict: text; score: a finite "
                               "number; checklist: items with id, passed and credit)")
    return row


def cohort_report(folder: str) -> dict[str, Any]:
    """The psychometrics of a `teach cohort` folder, with how long the cohort took to run."""
    from pathlib import Path

    from robopatient.teaching.psychometrics import analyse
    path = Path(folder)
    try:
        meta = files.read_json(path / "cohort.json", "meta")
        lines = files.read_text(path / "exams.jsonl", "events").splitlines()
        rows = []
        for number, line in enumerate(lines, 1):
            if line.strip():
                try:
                    rows.append(_cohort_row(files.loads_json(line, path / "exams.jsonl"), path / "exams.jsonl"))
                except InputError as exc:
                    raise InputError(path / "exams.jsonl", exc.message, f"line {number}") from exc
    except InputError as exc:
        raise InputError(exc.path or path, f"not a readable cohort folder: {exc.detail()}") from exc
    if not rows or not isinstance(meta, dict) or not all(isinstance(r, dict) for r in rows):
        raise InputError(path, "the cohort holds no exams (cohort.json, exams.jsonl)")
    result = analyse(rows)
    minutes = round(float(meta.get("elapsed_s", 0)) / 60, 3)
    result.update(cohort=str(path), seed=meta.get("seed"), cohort_minutes=minutes,
                  cohort_load_average=meta.get("load_average"))
    return result


def _print_cohort(r: dict[str, Any]) -> None:
    print(f"cohort {r['cohort']}: {r['exams']} exams, trainees {r['trainees']}, cases {', '.join(r['cases'])}; "
          f"ran in {r['cohort_minutes']:.2f} min (load {r['cohort_load_average']})")
    print(f"pass rate per exam: {r['pass_rate']}; passed every case: {r['passed_every_case']}")
    print(f"mean score: {r['mean_score']}; AUC per trainee {r['auc_trainee']:.3f}, per exam {r['auc_exam']:.3f}")
    print(f"Cronbach's alpha {r['cronbach_alpha']} over {len(r['alpha_items'])} items: {', '.join(r['alpha_items'])}")
    print(f"{'item':<18} {'exams':>6} {'r_pb(group)':>11} {'r(item,rest)':>12}  pass rate novice / expert")
    for i in r["items"]:
        rate = i["pass_rate"]
        print(f"{i['id']:<18} {i['applied']:>6} {i['r_pb_group'] if i['r_pb_group'] is not None else '-':>11} "
              f"{i.get('r_item_rest') if i.get('r_item_rest') is not None else '-':>12}  "
              f"{rate.get('novice')} / {rate.get('expert')}")
    for c, rates in r["pass_rate_by_case"].items():
        print(f"  {c}: {rates}")


def run(args: argparse.Namespace) -> int:
    if args.cohort:
        result = cohort_report(args.cohort)  # a bad folder: one line naming it, exit 2 (cli.main)
        verdicts = judge(result, COHORT_JUDGED)
        attach(result, verdicts)
        if args.json:
            print(files.to_json(result, indent=1))
        else:
            _print_cohort(result)
            print("\n".join(["", *lines(verdicts)]))
        return exit_status(verdicts, args)
    result = measure_latency(args.presses) | measure_throughput(args.block, args.repeats)
    verdicts = judge(result, JUDGED)
    attach(result, verdicts)
    if args.json:
        print(files.to_json(result, indent=1))
        return exit_status(verdicts, args)
    print(f"frame -> sound call: median {result['frame_to_sound_call_ms_median']:.3f} ms, "
          f"p90 {result['frame_to_sound_call_ms_p90']:.3f} ms, max {result['frame_to_sound_call_ms_max']:.3f} ms "
          f"over {result['sounds']} sounds (target: median < 1 ms)")
    print(f"  side by side: study pipeline alone {result['pipeline_only_ms_median']:.3f} ms per frame; "
          f"sound call / pipeline = {result['sound_call_vs_pipeline_ratio']:.2f}")
    for name in ("appendicitis", "peritonitis"):
        print(f"pain model ({name}): {result[f'pain_frames_per_s_block_{name}']:,.0f} frames/s in blocks of "
              f"{result['block_frames']:,}; {result[f'pain_frames_per_s_single_{name}']:,.0f} frames/s one frame "
              "per call (target: >= 100,000 frames/s)")
    print("\n".join(["", *lines(verdicts)]))
    return exit_status(verdicts, args)
