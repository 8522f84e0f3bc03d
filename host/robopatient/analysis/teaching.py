"""Teaching exams in `robopatient analyze`: every exam folder found, and a per-trainee table.

Reads only (an exam without a debrief is reported as interrupted, not marked on disk: the
kiosk marks it when it next runs).
"""

from __future__ import annotations

import os
from pathlib import Path
from statistics import mean

from robopatient import reference_format as rf
from robopatient.teaching import exam_log


def find_exams(paths: list[str | Path], skipped: list[str] | None = None) -> list[dict]:
    """One row per exam folder under `paths` (see exam_log.list_exams), oldest first. Each data
    folder is listed once (not once per exam in it: that made analyze quadratic in exams)."""
    parents: dict[Path, set[Path]] = {}
    for path in map(Path, paths):
        if not path.is_dir():
            continue
        for dirpath, dirnames, filenames in os.walk(path):
            dirnames.sort()
            if exam_log.META in filenames:
                dirnames[:] = []
                here = Path(dirpath).resolve()
                parents.setdefault(here.parent, set()).add(here)
    rows = []
    for parent, wanted in parents.items():
        for r in exam_log.list_exams(parent, recover=False, skipped=skipped):
            if Path(r["folder"]).resolve() in wanted:
                if r["status"] == "running":
                    r["status"] = "interrupted"  # or still running: either way it has no debrief
                rows.append(r)
    return sorted(rows, key=lambda r: (r["created"], r["folder"]))


def has_study_data(path: str | Path) -> bool:
    """Whether `path` holds study sessions or reference-format folders (not only exams)."""
    path = Path(path)
    if path.is_file():
        return True
    for dirpath, dirnames, filenames in os.walk(path):
        if "session.json" in filenames or any(rf.parse_table_name(n) for n in filenames):
            return True
        dirnames[:] = [d for d in dirnames if not (Path(dirpath) / d / exam_log.META).is_file()]
    return False


def trainee_rows(exams: list[dict]) -> list[dict]:
    """Per trainee: exams, finished, interrupted, cases, mean / best / last score, mean coverage,
    tender regions named right."""
    out = []
    for trainee in sorted({e["trainee"] or "(unnamed)" for e in exams}):
        mine = [e for e in exams if (e["trainee"] or "(unnamed)") == trainee]
        done = [e for e in mine if e["status"] == "finished"]
        scores = [float(e["score"]) for e in done if e.get("score") is not None]
        cover = [float(e["coverage"]) for e in done if e.get("coverage") is not None]
        out.append({
            "trainee": trainee, "exams": len(mine), "finished": len(done),
            "interrupted": sum(e["status"] == "interrupted" for e in mine),
            "cases": ", ".join(sorted({e["case"] for e in mine})),
            "mean_score": round(mean(scores), 2) if scores else None,
            "best_score": max(scores) if scores else None, "last_score": scores[-1] if scores else None,
            "mean_coverage": round(mean(cover), 4) if cover else None,
            "correct": sum(bool(e.get("correct")) for e in done),
        })
    return out
