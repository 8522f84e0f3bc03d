"""Teaching exams in `robopatient analyze`: every exam folder found, a per-trainee table, and what
the teaching figures show of each finished exam (analysis.teaching_figures draws them).

Reads only (an exam without a debrief is reported as interrupted, not marked on disk: the
kiosk marks it when it next runs).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from statistics import mean

from robopatient import reference_format as rf
from robopatient.records.errors import RecordError
from robopatient.teaching import exam_log
from robopatient.teaching.abdomen import REGIONS
from robopatient.teaching.presses import BANDS

BAND_LIMITS = ("touch_min_n", "light_max_n", "deep_min_n", "safe_limit_n")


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


def _number(d: dict, key: str, where: Path) -> float:
    v = d.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise RecordError(where, f"{key}: expected a finite number, got {str(v)[:40]}")
    return float(v)


def _regions(cov: dict, key: str, where: Path) -> list[str]:
    v = cov.get(key, [])
    if not isinstance(v, list) or not all(r in REGIONS for r in v):
        raise RecordError(where, f"coverage.{key}: expected a list of region names")
    return v


def exam_details(exams: list[dict], pass_mark: float, skipped: list[str] | None = None) -> list[dict]:
    """What the teaching figures show of each finished exam, from its debrief and exam.json:
    trainee, case, when, score, verdict, the regions examined lightly and deeply (and where deep
    palpation was appropriate), each press's peak force and band, the band limits and the pass
    mark the exam was judged by (its own configuration; `pass_mark` for an exam without one). A
    debrief whose fields are not what the kiosk writes is skipped and named in `skipped`."""
    out = []
    for e in exams:
        if e["status"] != "finished":
            continue
        folder = Path(e["folder"])
        where = folder / exam_log.DEBRIEF
        try:
            d = exam_log.load_debrief(folder)
            meta = exam_log.read_meta(folder)
            cov = d.get("coverage")
            bands, presses = d.get("bands"), d.get("presses")
            if not isinstance(cov, dict) or not isinstance(bands, dict) or not isinstance(presses, list):
                raise RecordError(where, "expected coverage, bands and presses as the kiosk writes them")
            if not all(isinstance(p, dict) and p.get("band") in BANDS for p in presses):
                raise RecordError(where, f"presses: each with a band ({', '.join(BANDS)}) and a peak force")
            teaching = meta.get("config", {}).get("teaching", {}) if isinstance(meta.get("config"), dict) else {}
            mark = teaching.get("pass_mark", pass_mark) if isinstance(teaching, dict) else pass_mark
            out.append({
                "folder": str(folder), "trainee": e["trainee"] or "(unnamed)", "case": e["case"],
                "case_title": str(d.get("case_title") or e["case"]), "created": e["created"],
                "score": _number(d, "score", where), "verdict": str(d.get("verdict", "")),
                "light": _regions(cov, "light", where), "deep": _regions(cov, "deep", where),
                "deep_required": _regions(cov, "deep_required", where),
                "presses": [{"peak_n": _number(p, "peak_n", where), "band": p["band"]} for p in presses],
                "bands": {k: _number(bands, k, where) for k in BAND_LIMITS},
                "pass_mark": _number({"pass_mark": mark}, "pass_mark", folder / exam_log.META),
            })
        except RecordError as exc:
            if skipped is not None:
                skipped.append(f"exam left out of the figures: {exc}")
    return out
