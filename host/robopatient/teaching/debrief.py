"""The debrief of one exam: a checklist an OSCE examiner would sign, a score and a verdict.

Computed from the exam's frames cut into presses (presses.py) and its pain events. Each item of
the checklist has an `id`, whether it `passed`, whether it is `critical`, its `credit` (0..1), a
`detail` (what happened) and a `tip` (what to do next time):

- asked_first: the trainee asked where it hurts before touching (left out for exams from before
  the patient could be asked);
- light_coverage: every region examined lightly (a light press held `dwell_s` over it);
- deep_coverage: deeply where appropriate: not where light palpation already hurt (easing off
  there is right) and not at all in generalised peritonism (light palpation is enough);
- away_first: the first press and the first deep press not in or next to a tender region;
- tender_last: in each band where the tender area and other regions were examined, the tender
  area after every other region;
- responds_to_pain: after each moderate or severe reaction the force fell by half within
  `response_s` (TEACHING.md: the face watched);
- gentle: no more than `jabs_allowed` presses rising faster than `jab_rate_n_per_s`;
- severe_pain: at most `severe_pain_max_s` at pain >= the severe level (pain kept up);
- tender_repeats: a region found tender not made to hurt again more than `tender_repeats_allowed`;
- safe_force: at most `safe_excess_allowed_s` above `safe_limit_n`;
- time: at least `min_time_per_region_s` per region and band the case asks to examine;
- conclusion: where it is tender (conclusion.py);
- signs: the signs named were found in this exam (and those found by gentle tests named - a
  cough, taps, Murphy's manoeuvre, a light touch on a guarded area, as the patient showed them;
  rebound is never asked for: current teaching avoids eliciting it).
Items that cannot apply (no tender area, no reaction to respond to) are left out and the weights
re-normalised: never free marks. Score = 100 x the weighted mean credit of the items that apply;
the verdict is "pass" when the score reaches `pass_mark` and no critical item failed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robopatient.config import TeachingConfig
from robopatient.teaching import presses as pr
from robopatient.teaching.abdomen import REGION_TITLES, REGIONS
from robopatient.teaching.cases import Case
from robopatient.teaching.conclusion import SIGNS, Conclusion, judge
from robopatient.teaching.presses import MAX_GAP_S, Press, frame_durations  # noqa: F401  (re-exported)
from robopatient.teaching.signs import asked_first, first_touch_s, sign_summary

ITEMS: dict[str, tuple[str, str]] = {  # id -> (title, weight setting)
    "asked_first": ("Asked where it hurts before touching", "score_asked"),
    "light_coverage": ("Every region palpated lightly", "score_light"),
    "deep_coverage": ("Deep palpation where appropriate", "score_deep"),
    "away_first": ("Started away from the pain", "score_away"),
    "tender_last": ("Tender area examined last", "score_order"),
    "responds_to_pain": ("Eased off when the patient reacted", "score_response"),
    "gentle": ("Gentle, gradual pressure (no jabs)", "score_gentle"),
    "severe_pain": ("Severe pain not kept up", "score_severe"),
    "tender_repeats": ("Tender area not pressed again and again", "score_repeats"),
    "safe_force": ("Force within the safe limit", "score_force"),
    "time": ("Adequate time for the examination", "score_time"),
    "conclusion": ("Conclusion", "score_answer"),
    "signs": ("Signs named were found", "score_signs"),
}


@dataclass
class ExamFrames:
    t_s: np.ndarray  # since the exam began
    force_n: np.ndarray
    cop_mm: np.ndarray  # (n, 2)
    region: np.ndarray  # index into REGIONS, -1 off
    pain: np.ndarray
    felt: np.ndarray | None = None  # where the pain is felt (index into REGIONS, -1 none); None: under the hand

    @staticmethod
    def empty() -> "ExamFrames":
        return ExamFrames(np.empty(0), np.empty(0), np.empty((0, 2)), np.empty(0, dtype=np.int64), np.empty(0),
                          np.empty(0, dtype=np.int64))


def neighbourhood(regions) -> set[str]:
    """The regions and those next to them (sharing an edge or a corner on the 3 x 3 map)."""
    out = set()
    for r in regions:
        row, col = divmod(REGIONS.index(r), 3)
        out |= {REGIONS[i * 3 + j] for i in range(max(row - 1, 0), min(row + 2, 3))
                for j in range(max(col - 1, 0), min(col + 2, 3))}
    return out


def _titles(regions) -> str:
    return ", ".join(REGION_TITLES[r] for r in regions)


def _downsample(rows: np.ndarray, points: int) -> list[list[float]]:
    if len(rows) > points:
        rows = rows[np.linspace(0, len(rows) - 1, points).round().astype(int)]
    return np.round(rows, 3).tolist()


@dataclass(frozen=True)
class Debrief:
    case: str
    case_title: str
    verdict: str  # pass, fail
    score: float
    checklist: list[dict[str, Any]]
    coverage: dict[str, Any]
    tender_regions: list[str]
    tender_examined_last: bool | None
    max_force_n: float
    time_above_limit_s: float
    pain_events: list[dict[str, Any]]
    pain_summary: dict[str, Any]
    answer: dict[str, Any]
    signs: dict[str, dict[str, bool]]
    duration_s: float
    score_parts: dict[str, float]
    presses: list[dict[str, Any]]
    path: list[list[float]]
    force: list[list[float]]
    bands: dict[str, float]
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "extra"}
        d.update(self.extra)
        return d

    def summary_text(self) -> str:
        cov, ps = self.coverage, self.pain_summary
        lines = [f"Case: {self.case_title} ({self.case})   {self.verdict.upper()}   score {self.score:.0f}/100   "
                 f"duration {self.duration_s:.1f} s",
                 f"Light palpation: {len(cov['light'])}/9 regions; deep: "
                 f"{len(set(cov['deep']) & set(cov['deep_required']))}/{len(cov['deep_required'])} where "
                 f"appropriate; {len(self.presses)} presses",
                 f"Maximum force {self.max_force_n:.1f} N; {self.time_above_limit_s:.1f} s above "
                 f"{self.bands['safe_limit_n']:g} N",
                 f"Pain events: {ps['count']}, peak pain {ps['peak']:.0f}, {ps['severe_s']:.1f} s severe"
                 + "".join(f"; {n} {k.replace('_', ' ')}" for k, n in ps["by_cause"].items() if n),
                 f"Conclusion: {self.answer['detail']}"]
        for item in self.checklist:
            mark = "x" if item["passed"] else ("!" if item["critical"] else " ")
            lines.append(f"  [{mark}] {item['item']}: {item['detail']}" + ("" if item["passed"] else
                                                                          f" - {item['tip']}"))
        return "\n".join(lines)


def elicited_signs(case: Case, plist: list[Press], events: list[dict[str, Any]],
                   release_rates: list[float]) -> dict[str, dict[str, bool]]:
    """For each sign the case models: whether the trainee did the manoeuvre, and whether it was positive."""
    out: dict[str, dict[str, bool]] = {}
    if case.rebound is not None:
        rb = case.rebound
        tested = any(p.peak_n >= rb.min_force_n and rate > rb.rate_n_per_s for p, rate in zip(plist, release_rates))
        out["rebound"] = {"elicited": tested, "positive": any(e["kind"] == "rebound" for e in events)}
    for term in case.referred:
        name = "rovsing"  # referred tenderness: Rovsing's sign
        tested = any(p.region == term.region and p.peak_n >= term.onset_n for p in plist)
        out[name] = {"elicited": tested, "positive": any(e.get("sign") == name for e in events)}
    return out


def release_rate(t: np.ndarray, f: np.ndarray) -> float:
    """N/s from 80 % to 20 % of the peak on a press's falling part (t, f from its peak on)."""
    return pr.rise_rate(-t[::-1], f[::-1])


def compute_debrief(case: Case, frames: ExamFrames, pain_events: list[dict[str, Any]], *,
                    conclusion: Conclusion | None, config: TeachingConfig,
                    duration_s: float | None = None, sign_records: list[dict[str, Any]] | None = None,
                    asked_s: list[float] | None = None) -> Debrief:
    """`conclusion` None: the trainee gave none (the exam ended unanswered). `sign_records`: the
    pain model's tests of the signs (signs.py), `asked_s`: when the trainee asked where it hurts;
    None (an exam from before the patient could be asked): the items they judge are left out."""
    c = config
    t, f = frames.t_s, frames.force_n
    plist = pr.segment(t, f, frames.region, frames.pain, c, frames.felt)
    releases = []
    for p in plist:
        a, b = np.searchsorted(t, [p.t_peak_s, p.t_end_s])
        b = min(b + 2, len(t))
        releases.append(release_rate(t[a:b], f[a:b]) if b - a > 1 else 0.0)
    if duration_s is None:
        duration_s = float(t[-1] - t[0]) if len(t) else 0.0
    dt = frame_durations(t)
    tender = case.tender_regions
    focal = 0 < len(tender) < len(REGIONS)
    generalised = len(tender) == len(REGIONS)
    mild, severe = c.levels[0], c.levels[-1]
    items: list[dict[str, Any]] = []

    def add(item_id: str, passed: bool, detail: str, tip: str, credit: float | None = None) -> None:
        title, weight = ITEMS[item_id]
        items.append({"id": item_id, "item": title, "passed": bool(passed),
                      "critical": item_id in c.critical_items, "credit": round(float(passed if credit is None
                                                                                     else credit), 4),
                      "weight": float(getattr(c, weight)), "detail": detail, "tip": "" if passed else tip})

    # ---- asking first (TEACHING.md: ask where it hurts; then start away from it)
    if asked_s is not None:
        touch = first_touch_s(t, f, c.touch_min_n)
        add("asked_first", asked_first(asked_s, t, f, c.touch_min_n),
            (f"asked at {min(asked_s):.1f} s" if asked_s else "not asked")
            + (f"; first touch at {touch:.1f} s" if touch is not None else "; never touched"),
            "Ask the patient where it hurts before you touch the abdomen")

    # ---- coverage
    light = pr.examined(plist, "light", c.dwell_s)
    deep = pr.examined(plist, "deep", c.dwell_s)
    light_hurt = sorted({p.region for p in plist if p.band == "light" and p.region and p.pain_here >= mild},
                        key=REGIONS.index)
    deep_required = [] if generalised else [r for r in REGIONS if r not in light_hurt]
    brief = sorted({p.region for p in plist if p.band == "light" and p.region and not p.examines(c.dwell_s)
                    and p.region not in light}, key=REGIONS.index)
    between = [p for p in plist if p.band == "intermediate"]
    missing = [r for r in REGIONS if r not in light]
    detail = f"{len(light)} of 9 regions examined lightly"
    if brief:
        detail += f"; too brief to count (under {c.dwell_s:g} s): {_titles(brief)}"
    if between:
        detail += (f"; {len(between)} press(es) between the bands ({c.light_max_n:g}-{c.deep_min_n:g} N) "
                   "counted as neither")
    add("light_coverage", not missing, detail,
        f"Palpate lightly (up to {c.light_max_n:g} N), holding each press about {c.dwell_s:g} s: {_titles(missing)}",
        len(light) / len(REGIONS))
    if deep_required:
        missing_deep = [r for r in deep_required if r not in deep]
        done = len(deep_required) - len(missing_deep)
        detail = f"{done} of {len(deep_required)} regions examined deeply"
        if light_hurt:
            detail += f"; not needed where light palpation hurt: {_titles(light_hurt)} (easing off there is right)"
        add("deep_coverage", not missing_deep, detail,
            f"Palpate deeply (from {c.deep_min_n:g} N), holding each press about {c.dwell_s:g} s: "
            f"{_titles(missing_deep)}", done / len(deep_required))

    # ---- order
    near = neighbourhood(tender) if focal else set()
    order: bool | None = None
    if focal and len(near) < len(REGIONS) and plist:
        first = [("first press", next((p.region for p in plist if p.region), None)),
                 ("first deep press", next((p.region for p in plist if p.region and p.band == "deep"), None))]
        judged = [(what, r) for what, r in first if r is not None]
        bad = [(what, r) for what, r in judged if r in near]
        add("away_first", not bad, "; ".join(f"{what}: {REGION_TITLES[r]}" for what, r in judged),
            f"Start away from the painful area (not in or next to {_titles(tender)}): "
            + "; ".join(f"the {what} was in the {REGION_TITLES[r]}" for what, r in bad))
    if focal:
        verdicts = []
        for band, ex in (("light", light), ("deep", deep)):
            t_tender = [s for r, s in ex.items() if r in tender]
            t_other = [s for r, s in ex.items() if r not in tender]
            if t_tender and t_other:
                verdicts.append((band, min(t_tender) > max(t_other)))
        if verdicts:
            order = all(ok for _, ok in verdicts)
            add("tender_last", order, "; ".join(f"{band}: {'last' if ok else 'not last'}" for band, ok in verdicts),
                "Examine the tender area last in each pass: "
                + ", ".join(band for band, ok in verdicts if not ok) + " pass")

    # ---- pain and force
    levels = sorted({e["level"] for e in pain_events})
    reactions = [e for e in pain_events if e["pain"] >= c.levels[1] - 1e-9 or e["kind"] == "rebound"]
    if reactions:
        late = []
        for e in reactions:
            te = float(e["t_s"])
            at = float(np.interp(te, t, f)) if len(t) else 0.0
            window = (t > te) & (t <= te + c.response_s)
            if at >= c.touch_min_n and window.any() and f[window].min() > 0.5 * at:
                late.append(e)
        ok = len(reactions) - len(late)
        add("responds_to_pain", not late, f"eased off after {ok} of {len(reactions)} moderate or severe reactions"
            + "".join(f"; not at {float(e['t_s']):.1f} s ({e['level']}, "
                      f"{REGION_TITLES.get(e['region'] or '', 'off the map')})" for e in late[:3])
            + (f"; and {len(late) - 3} more" if len(late) > 3 else ""),
            f"Watch the face: when the patient reacts, halve the force within {c.response_s:g} s",
            ok / len(reactions))
    jabs = [p for p in plist if p.rise_n_per_s > c.jab_rate_n_per_s and p.peak_n >= c.jab_min_n]
    if plist:
        add("gentle", len(jabs) <= c.jabs_allowed,
            f"{len(jabs)} jab(s) (rising faster than {c.jab_rate_n_per_s:g} N/s) in {len(plist)} presses",
            f"Press gradually (take about half a second to reach depth): {len(jabs)} presses rose too fast")
    severe_s = float(dt[frames.pain >= severe].sum()) if len(t) else 0.0
    add("severe_pain", severe_s <= c.severe_pain_max_s + 1e-9,
        f"{severe_s:.1f} s at severe pain (allowed {c.severe_pain_max_s:g} s)",
        "Do not keep up severe pain: ease off at once when the patient cries out")
    found: dict[str, int] = {}
    repeats: dict[str, int] = {}
    for i, p in enumerate(plist):
        if p.region is None or p.pain_here < mild:
            continue
        if p.region in found:
            repeats[p.region] = repeats.get(p.region, 0) + 1
        else:
            found[p.region] = i
    if found:
        over = {r: n for r, n in repeats.items() if n > c.tender_repeats_allowed}
        add("tender_repeats", not over, f"found tender: {_titles(sorted(found, key=REGIONS.index))}"
            + "".join(f"; made to hurt {n} more time(s): {REGION_TITLES[r]}" for r, n in repeats.items()),
            "Once an area is found tender, do not press it again and again: "
            + ", ".join(f"{REGION_TITLES[r]} x{n + 1}" for r, n in over.items()))
    max_force = float(f.max()) if len(f) else 0.0
    above = float(dt[f > c.safe_limit_n].sum()) if len(f) else 0.0
    add("safe_force", above <= c.safe_excess_allowed_s + 1e-9,
        f"maximum {max_force:.0f} N; {above:.1f} s above {c.safe_limit_n:g} N",
        f"Press no harder than needed: stay below {c.safe_limit_n:g} N", max(0.0, 1.0 - above / c.excess_zero_s))
    needed = c.min_time_per_region_s * (len(REGIONS) + len(deep_required))
    add("time", duration_s >= needed - 1e-9, f"{duration_s:.0f} s for {len(REGIONS) + len(deep_required)} "
        f"region examinations (at least {needed:.0f} s)",
        "Take your time: hold each press and watch the face", min(1.0, duration_s / needed) if needed > 0 else 1.0)

    # ---- the conclusion and the signs
    verdict_answer = judge(conclusion, tender)
    add("conclusion", verdict_answer["correct"], verdict_answer["detail"],
        "State where it is tender (or nowhere, or generalised tenderness), from what you found")
    signs = elicited_signs(case, plist, pain_events, releases)
    if sign_records is not None:  # the gentle tests and special signs, as the patient showed them
        signs = {**sign_summary(case, sign_records), **signs}
        signs = {k: signs[k] for k in case.signs if k in signs}
    named = set(conclusion.signs) if conclusion is not None else set()
    positive = {s for s, v in signs.items() if v["positive"]}
    if named or positive - {"rebound"}:
        unfounded = sorted(named - positive)
        unnamed = sorted(positive - named - {"rebound"})
        detail = ("named: " + (", ".join(SIGNS[s] for s in sorted(named)) or "none")
                  + "; found: " + (", ".join(SIGNS[s] for s in sorted(positive)) or "none"))
        add("signs", not unfounded and not unnamed, detail,
            "; ".join(([f"not found in this exam: {', '.join(SIGNS[s] for s in unfounded)}"] if unfounded else [])
                      + ([f"found but not named: {', '.join(SIGNS[s] for s in unnamed)}"] if unnamed else [])))

    total_w = sum(i["weight"] for i in items) or 1.0
    score = 100.0 * sum(i["weight"] * i["credit"] for i in items) / total_w
    critical_failed = [i["id"] for i in items if i["critical"] and not i["passed"]]
    verdict = "pass" if score >= c.pass_mark - 1e-9 and not critical_failed else "fail"
    by_cause = {k: sum(e.get("cause") == k for e in pain_events)
                for k in ("tenderness", "referred", "excess_force", "rebound")}
    felt = [e.get("felt_in") or e.get("region") for e in pain_events]
    touching = f >= c.touch_min_n
    path_rows = np.column_stack([t, frames.cop_mm])[touching & np.isfinite(frames.cop_mm).all(axis=1)]
    answer = {"answered": conclusion is not None, "correct": verdict_answer["correct"],
              "named": (None if conclusion is None or conclusion.kind == "none" else
                        "generalised" if conclusion.kind == "generalised" else conclusion.first_region),
              **(conclusion.to_dict() if conclusion is not None else {"kind": None, "regions": [], "signs": []}),
              **{k: verdict_answer[k] for k in ("expected", "missed", "wrong", "detail")}}
    return Debrief(
        case=case.name, case_title=case.title, verdict=verdict, score=round(score, 2),
        checklist=items,
        coverage={"light": sorted(light, key=light.__getitem__), "deep": sorted(deep, key=deep.__getitem__),
                  "deep_required": deep_required, "light_hurt": light_hurt,
                  "intermediate_presses": len(between),
                  "fraction": round((len(light) + sum(r in deep for r in deep_required))
                                    / (len(REGIONS) + len(deep_required)), 4)},
        tender_regions=list(tender), tender_examined_last=order, max_force_n=round(max_force, 3),
        time_above_limit_s=round(above, 3), pain_events=pain_events,
        pain_summary={"count": len(pain_events), "peak": round(float(frames.pain.max()) if len(t) else 0.0, 2),
                      "severe_s": round(severe_s, 3), "levels": levels, "by_cause": by_cause,
                      "by_region": {r: felt.count(r) for r in REGIONS if r in felt},
                      "referred": [{"t_s": e["t_s"], "felt_in": e.get("felt_in"), "hand_at": e.get("region"),
                                    "sign": e.get("sign")} for e in pain_events if e.get("cause") == "referred"]},
        answer=answer, signs=signs, duration_s=round(float(duration_s), 3),
        score_parts={i["id"]: i["credit"] for i in items}, presses=[p.to_dict() for p in plist],
        path=_downsample(path_rows, c.debrief_points),
        force=_downsample(np.column_stack([t, f]), c.debrief_points),
        bands={"touch_min_n": c.touch_min_n, "light_max_n": c.light_max_n, "deep_min_n": c.deep_min_n,
               "safe_limit_n": c.safe_limit_n})
