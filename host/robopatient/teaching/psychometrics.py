"""How well the exam verdict measures skill, on a cohort of known novices and experts.

- pass rates per group (per exam, and trainees who passed every case);
- AUC of the score separating experts from novices (per trainee: the mean over the cases; and
  per exam): Mann-Whitney U / (n1 n2), from scipy;
- Cronbach's alpha of the checklist items: per trainee, each item's mean credit over the cases
  where it applied; items that did not apply to every trainee are left out (listwise);
- each item's discrimination: the point-biserial correlation of passing it with the group
  (expert = 1) over the exams where it applied (scipy), its corrected item-total correlation
  (with the rest of the items, per trainee), pass rates per group.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np
from scipy import stats


def cronbach_alpha(items: np.ndarray) -> float:
    """(subjects, items) -> alpha = k/(k-1) (1 - sum of item variances / variance of the total).
    Written out: scipy has no Cronbach's alpha, and this is its definition."""
    k = items.shape[1]
    if k < 2 or len(items) < 2:
        return float("nan")
    total_var = items.sum(axis=1).var(ddof=1)
    return float(k / (k - 1) * (1.0 - items.var(axis=0, ddof=1).sum() / total_var)) if total_var > 0 else float("nan")


def auc(positive: list[float] | np.ndarray, negative: list[float] | np.ndarray) -> float:
    """P(a positive scores above a negative), ties counting half: Mann-Whitney U / (n1 n2)."""
    if not len(positive) or not len(negative):
        return float("nan")
    u = stats.mannwhitneyu(positive, negative, alternative="two-sided").statistic
    return float(u / (len(positive) * len(negative)))


def _r(x: np.ndarray, y: np.ndarray, fn=stats.pointbiserialr) -> float | None:
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    return round(float(fn(x, y).statistic), 4)


def analyse(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The psychometrics of a cohort's exam records (teaching.cohort.run_cohort's rows)."""
    groups = sorted({r["group"] for r in rows})
    trainees: dict[str, dict[str, Any]] = {}
    for r in rows:
        t = trainees.setdefault(r["trainee"], {"group": r["group"], "scores": [], "passed": [],
                                               "items": defaultdict(list)})
        t["scores"].append(r["score"])
        t["passed"].append(r["verdict"] == "pass")
        for item in r["checklist"]:
            t["items"][item["id"]].append(item["credit"])
    cases = sorted({r["case"] for r in rows})
    out: dict[str, Any] = {"exams": len(rows), "trainees": {g: sum(t["group"] == g for t in trainees.values())
                                                             for g in groups}, "cases": cases}
    out["pass_rate"] = {g: round(float(np.mean([r["verdict"] == "pass" for r in rows if r["group"] == g])), 4)
                        for g in groups}
    out["pass_rate_by_case"] = {c: {g: round(float(np.mean([r["verdict"] == "pass" for r in rows
                                                            if r["group"] == g and r["case"] == c])), 4)
                                    for g in groups} for c in cases}
    out["passed_every_case"] = {g: round(float(np.mean([all(t["passed"]) for t in trainees.values()
                                                        if t["group"] == g])), 4) for g in groups}
    mean = {g: [float(np.mean(t["scores"])) for t in trainees.values() if t["group"] == g] for g in groups}
    out["mean_score"] = {g: round(float(np.mean(v)), 2) for g, v in mean.items()}
    out["auc_trainee"] = round(auc(mean.get("expert", []), mean.get("novice", [])), 4)
    out["auc_exam"] = round(auc([r["score"] for r in rows if r["group"] == "expert"],
                                [r["score"] for r in rows if r["group"] == "novice"]), 4)
    ids = list(dict.fromkeys(i["id"] for r in rows for i in r["checklist"]))
    complete = [i for i in ids if all(t["items"].get(i) for t in trainees.values())]
    matrix = np.array([[np.mean(t["items"][i]) for i in complete] for t in trainees.values()])
    out["alpha_items"] = complete
    out["cronbach_alpha"] = round(cronbach_alpha(matrix), 4) if len(complete) > 1 else None
    table = []
    for i in ids:
        got = [(r["group"] == "expert", item["passed"]) for r in rows for item in r["checklist"] if item["id"] == i]
        g = np.array([a for a, _ in got], dtype=float)
        p = np.array([b for _, b in got], dtype=float)
        row = {"id": i, "applied": len(got), "r_pb_group": _r(p, g),
               "pass_rate": {name: round(float(p[g == (name == "expert")].mean()), 4) if (g == (name == "expert")).any()
                             else None for name in groups}}
        if i in complete:
            k = complete.index(i)
            rest = np.delete(matrix, k, axis=1).sum(axis=1)
            row["r_item_rest"] = _r(matrix[:, k], rest, stats.pearsonr)
        table.append(row)
    out["items"] = table
    return out
