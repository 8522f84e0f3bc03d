"""`robopatient bench history`: the trainee index over many exams: build, update, query.

Writes `--exams` synthetic exam folders (exam.json and a debrief of the current format: verdict,
score, checklist) for `--trainees` trainees into a temporary data folder (or `--dir`), then
measures side by side in one run:
- the first build of the index (every folder read);
- an update with nothing changed (what every query does first: the data folder unchanged, so only
  running exams are looked at), median of repeats; and a full scan (every folder's stamp, done at
  least once a minute and whenever an exam folder is added or removed);
- an update after `--added` new exams (only those are read);
- a trainee's history query (update + select + recurring misses), median and worst of repeats;
- the whole folder's history (every trainee).
Target: a trainee's history query well under a second at 10,000 exams.
"""

from __future__ import annotations

import argparse
import random
import statistics
import tempfile
import time
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from robopatient import files
from robopatient.progress import progress
from robopatient.records.trainee_index import DEBRIEF, META, MTIME_RESOLUTION_S, TraineeIndex
from robopatient.verdicts import Target, attach, exit_status, judge, lines

TARGET_QUERY_S = 0.5
JUDGED = [Target("query_trainee_s_median", "<", TARGET_QUERY_S, "s",
                 "judgement call: the instructor's console answers a trainee's history without a wait")]
CASES = ("appendicitis", "cholecystitis", "normal", "peritonitis", "pancreatitis", "diverticulitis")
ITEMS = (("light_coverage", False), ("deep_coverage", False), ("tender_last", False), ("force_safe", True),
         ("answer", True), ("asks_first", False))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--exams", type=int, default=10_000, help="exam folders")
    parser.add_argument("--trainees", type=int, default=200, help="trainees they belong to")
    parser.add_argument("--added", type=int, default=10, help="exams added before the incremental update")
    parser.add_argument("--repeats", type=int, default=15, help="repeats of each timed query")
    parser.add_argument("--dir", help="write the exams here (kept) instead of a temporary folder")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def write_exams(data_dir: Path, n: int, trainees: int, start: int = 0, seed: int = 0) -> None:
    rng = random.Random(seed + start)
    t0 = datetime(2026, 1, 5, 8, 0, 0)
    for i in progress(range(start, start + n), total=n, desc="writing exams", unit="exam"):
        trainee = f"t{i % trainees:04d}"
        case = CASES[rng.randrange(len(CASES))]
        when = t0 + timedelta(minutes=7 * i)
        folder = data_dir / f"{trainee}_{case}_{when:%Y%m%d-%H%M%S}"
        folder.mkdir(parents=True)
        meta = {"schema": "robopatient.exam/1", "trainee": trainee, "mode": "practice",
                "case": {"name": case, "title": case.title()}, "created": when.isoformat(timespec="seconds")}
        (folder / META).write_text(files.to_json(meta))
        checklist: list[dict[str, Any]] = [{"id": k, "passed": rng.random() > 0.25, "critical": crit,
                                            "detail": f"{k} detail", "tip": f"{k} tip"} for k, crit in ITEMS]
        score = round(100 * sum(c["passed"] for c in checklist) / len(checklist), 1)
        failed = any(not c["passed"] and c["critical"] for c in checklist) or score < 60
        debrief = {"case": case, "score": score, "verdict": "fail" if failed else "pass",
                   "duration_s": round(rng.uniform(30, 200), 1), "checklist": checklist, "trainee": trainee}
        (folder / DEBRIEF).write_text(files.to_json(debrief))


def _time(fn: Any) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def measure(data_dir: Path, exams: int, trainees: int, added: int, repeats: int) -> dict[str, Any]:
    write_exams(data_dir, exams, trainees)
    # The data folder as a kiosk's is between exams: last changed more than its mtime resolution ago.
    time.sleep(MTIME_RESOLUTION_S + 0.1)
    index = TraineeIndex(data_dir)
    try:
        build = _time(index.update)
        n_rows = len(index.exams())
        warm = [_time(index.update) for _ in range(repeats)]
        full = [_time(lambda: index.update(full=True)) for _ in range(max(3, repeats // 3))]
        write_exams(data_dir, added, trainees, start=exams)
        time.sleep(MTIME_RESOLUTION_S + 0.1)
        incremental = _time(index.update)
        rng = random.Random(1)
        picks = [f"t{rng.randrange(trainees):04d}" for _ in range(repeats)]
        query = []
        for who in picks:
            t = time.perf_counter()
            index.update()
            (h,) = index.history(who)
            query.append(time.perf_counter() - t)
        everyone = [_time(lambda: index.history()) for _ in range(max(3, repeats // 5))]
        per_trainee = len(h.exams)
    finally:
        index.close()
    return {"exams": exams, "trainees": trainees, "rows": n_rows, "build_s": round(build, 4),
            "update_unchanged_s_median": round(statistics.median(warm), 4),
            "full_scan_s_median": round(statistics.median(full), 4),
            "update_after_added_s": round(incremental, 4), "added": added,
            "query_trainee_s_median": round(statistics.median(query), 4), "query_trainee_s_max": round(max(query), 4),
            "exams_per_trainee": per_trainee, "query_all_s_median": round(statistics.median(everyone), 4),
            "build_vs_update_ratio": round(build / statistics.median(warm), 1),
            "target_query_s": TARGET_QUERY_S,
            "pass": statistics.median(query) < TARGET_QUERY_S}


def run(args: argparse.Namespace) -> int:
    if args.exams < 1 or args.trainees < 1 or args.repeats < 1 or args.added < 0:
        print("robopatient bench history: --exams, --trainees and --repeats must be >= 1", flush=True)
        return 2
    if args.dir:
        data_dir = Path(args.dir)
        if data_dir.exists() and any(data_dir.iterdir()):
            print(f"robopatient bench history: {data_dir} is not empty", flush=True)
            return 2
        result = measure(data_dir, args.exams, args.trainees, args.added, args.repeats)
    else:
        with tempfile.TemporaryDirectory(prefix="bench-history-") as tmp:
            result = measure(Path(tmp), args.exams, args.trainees, args.added, args.repeats)
    verdicts = judge(result, JUDGED)
    attach(result, verdicts)
    if args.json:
        print(files.to_json(result, indent=1))
        return exit_status(verdicts, args)
    print(f"trainee index over {result['exams']:,} exams of {result['trainees']} trainees:")
    print(f"  build (every folder read)        {result['build_s']:.3f} s")
    print(f"  update, nothing changed (median) {result['update_unchanged_s_median']:.3f} s "
          f"(build / update = {result['build_vs_update_ratio']:.1f})")
    print(f"  full scan, every folder's stamp   {result['full_scan_s_median']:.3f} s (at least every minute)")
    print(f"  update after {result['added']} new exams       {result['update_after_added_s']:.3f} s")
    print(f"  a trainee's history ({result['exams_per_trainee']} exams, update + query): median "
          f"{result['query_trainee_s_median']:.3f} s, worst {result['query_trainee_s_max']:.3f} s "
          f"(target < {TARGET_QUERY_S} s: {'PASS' if result['pass'] else 'FAIL'})")
    print(f"  every trainee's history (median) {result['query_all_s_median']:.3f} s")
    print("\n".join(["", *lines(verdicts)]))
    return exit_status(verdicts, args)
