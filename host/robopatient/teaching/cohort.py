"""A simulated cohort of trainees, and the exam they sit, to test the assessment itself.

Each trainee's skills are drawn from the distribution of their group (novice or expert,
`DISTRIBUTIONS`); the trainee then examines every case. The exam runs on virtual time through
the same parts as a kiosk exam - the signal pipeline (per-cell forces as the plate would give
them, 80 Hz like the emulated board), the pain model, the level sounds and the debrief - without
the board model, the disk and the threads, so 400 trainees x all cases run in minutes.

A trainee acts on what it perceives, press by press: it eases off (with its own probability and
latency) when the patient reacts moderately or severely, plans its deep pass after the light one
(skipping regions that hurt when it has the habit), and concludes from what it found.

The distributions are judgement calls, chosen to describe a first-year student and an
experienced examiner as clinical teachers see them (thoroughness, a systematic order, force
control, gentleness, watching the face, a correct conclusion); they are not fitted to data.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import random
from dataclasses import dataclass
from typing import Any

import numpy as np

from robopatient.blocks import RawBlock
from robopatient.config import Config
from robopatient.signal.pipeline import Pipeline
from robopatient.sources.emulator.profiles import cell_weights
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import Case
from robopatient.teaching.conclusion import SIGNS, Conclusion, truth
from robopatient.teaching.debrief import Debrief, ExamFrames, compute_debrief, neighbourhood
from robopatient.teaching.pain import PainModel
from robopatient.teaching.reactions import LevelTracker, due_sounds, pain_event
from robopatient.teaching.scripted_trainee import away_order

SCHEMA = "robopatient.cohort/1"
GROUPS = ("novice", "expert")

# skill -> (distribution, parameters, low, high) per group. beta(a, b); normal(mean, sd), clipped.
DISTRIBUTIONS: dict[str, dict[str, tuple[str, tuple[float, float], float, float]]] = {
    "novice": {
        "coverage": ("beta", (8.0, 3.0), 0.0, 1.0),      # P(a region is examined in a pass): ~0.73
        "order": ("beta", (2.0, 3.0), 0.0, 1.0),         # P(away from the pain first, tender last)
        "hold_s": ("normal", (0.65, 0.25), 0.15, 2.0),   # how long a press is held
        "light_n": ("normal", (12.0, 3.0), 5.0, 22.0),   # aimed light force
        "deep_n": ("normal", (34.0, 7.0), 18.0, 60.0),   # aimed deep force
        "force_sd_n": ("normal", (3.5, 1.0), 0.5, 8.0),  # press-to-press scatter (force control)
        "jab": ("beta", (1.5, 8.0), 0.0, 1.0),           # P(a press rises in a jab)
        "response": ("beta", (3.0, 3.0), 0.0, 1.0),      # P(easing off after a reaction)
        "latency_s": ("normal", (1.2, 0.4), 0.3, 3.0),   # how soon it eases off
        "gentle_tests": ("beta", (2.0, 3.0), 0.0, 1.0),  # P(no deep press where light hurt, no rapid release)
        "accuracy": ("beta", (6.0, 3.0), 0.0, 1.0),      # P(the right conclusion from what was found)
        "signs": ("beta", (2.0, 4.0), 0.0, 1.0),         # P(naming a sign found); false claims: the rest
    },
    "expert": {
        "coverage": ("beta", (40.0, 1.0), 0.0, 1.0),
        "order": ("beta", (12.0, 1.2), 0.0, 1.0),
        "hold_s": ("normal", (1.0, 0.2), 0.5, 2.0),
        "light_n": ("normal", (9.0, 1.2), 5.0, 14.0),
        "deep_n": ("normal", (27.0, 2.5), 21.0, 38.0),
        "force_sd_n": ("normal", (1.2, 0.4), 0.3, 3.0),
        "jab": ("beta", (1.0, 80.0), 0.0, 1.0),
        "response": ("beta", (20.0, 1.0), 0.0, 1.0),
        "latency_s": ("normal", (0.5, 0.15), 0.2, 1.0),
        "gentle_tests": ("beta", (12.0, 1.5), 0.0, 1.0),
        "accuracy": ("beta", (20.0, 1.0), 0.0, 1.0),
        "signs": ("beta", (8.0, 2.0), 0.0, 1.0),
    },
}
RATE_HZ = 80.0  # the emulated board's rate
GAP_S = (0.2, 0.5)  # between presses


@dataclass(frozen=True)
class Skills:
    coverage: float
    order: float
    hold_s: float
    light_n: float
    deep_n: float
    force_sd_n: float
    jab: float
    response: float
    latency_s: float
    gentle_tests: float
    accuracy: float
    signs: float


def draw_skills(group: str, rng: np.random.Generator) -> Skills:
    values = {}
    for name, (kind, (a, b), lo, hi) in DISTRIBUTIONS[group].items():
        v = rng.beta(a, b) if kind == "beta" else rng.normal(a, b)
        values[name] = float(min(max(v, lo), hi))
    return Skills(**values)


@dataclass(frozen=True)
class Planned:
    region: str
    force_n: float
    rise_s: float
    hold_s: float
    release_s: float


def _press(rng: random.Random, s: Skills, region: str, aim_n: float, *, fast_release: bool = False) -> Planned:
    jab = rng.random() < s.jab
    return Planned(region, max(rng.gauss(aim_n, s.force_sd_n), 4.0),
                   rng.uniform(0.03, 0.09) if jab else rng.uniform(0.35, 0.7),
                   max(rng.gauss(s.hold_s, 0.15), 0.1), 0.06 if fast_release else rng.uniform(0.4, 0.7))


def _profile(p: Planned, hold_s: float, rate_hz: float) -> np.ndarray:
    """Total force of one press (the emulator's cosine ramps), sampled from its start."""
    n = int(math.ceil((p.rise_s + hold_s + p.release_s) * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    ramp = lambda x: 0.5 - 0.5 * np.cos(np.pi * np.clip(x, 0.0, 1.0))  # noqa: E731
    up = ramp(t / p.rise_s)
    down = 1.0 - ramp((t - p.rise_s - hold_s) / p.release_s)
    return p.force_n * np.minimum(up, down)


class SimulatedExam:
    """One exam on virtual time: presses go through the pipeline, the pain model and the level
    sounds as in the kiosk; the trainee sees the reactions (pain events) as they come."""

    def __init__(self, config: Config, case: Case, amap: AbdomenMap):
        self.config, self.case, self.amap = config, case, amap
        c = config.teaching
        self.pipeline = Pipeline(config.signal, config.plate)
        self.model = PainModel(case, amap)
        self.levels = LevelTracker(c.levels, c.rearm_drop, c.refractory_s)
        self.cells = config.plate.cell_positions_mm
        self.t = 0.0
        self.seq = 0
        self.frames: list[tuple[np.ndarray, ...]] = []
        self.events: list[dict[str, Any]] = []
        self.sign_records: list[dict[str, Any]] = []  # the patient's tests of its signs (pain.py), as the kiosk keeps
        self.asks: list[float] = []

    def ask(self) -> None:
        """Where does it hurt? (asked now, before the next press)"""
        self.asks.append(self.t)

    def _run(self, total: np.ndarray, xy: tuple[float, float], commit: bool) -> list[dict[str, Any]]:
        n = len(total)
        t = self.t + np.arange(n) / RATE_HZ
        cells = np.outer(total, cell_weights(xy, self.cells))
        raw = RawBlock(np.arange(self.seq, self.seq + n), t, t, cells, np.zeros((n, 4), np.uint8), np.full(n, np.nan))
        block = self.pipeline.process(raw)
        frames = self.model.process(t, block.filtered_n, block.cop_mm, block.dfdt_n_per_s)
        events = [pain_event(self.model, frames, t, block.cop_mm, i, self.levels.names[lvl], kind)
                  for i, lvl, kind in due_sounds(self.levels, t, frames)]
        if commit:
            self.frames.append((t, block.filtered_n, block.cop_mm, frames.region, frames.pain, frames.felt))
            self.events += events
            self.sign_records += [{**r, "t_s": float(t[r["i"]]), "force_n": float(block.filtered_n[r["i"]])}
                                  for r in frames.signs]
            self.t = float(t[-1]) + 1.0 / RATE_HZ
            self.seq += n
        return events

    def _could_hurt(self, xy: tuple[float, float], force_n: float, moderate: float) -> bool:
        """Whether a steady press there could reach a moderate reaction (else no trial run is needed)."""
        probe = PainModel(self.case, self.amap)
        pain = probe.process(np.zeros(1), np.array([force_n * 1.1]), np.array([xy]), np.zeros(1)).pain[0]
        return bool(pain >= 0.8 * moderate)

    def press(self, p: Planned, react_s: float | None, gap_s: float) -> list[dict[str, Any]]:
        """Play a press (then a gap at rest); `react_s`: how soon after a moderate or severe
        reaction the trainee starts releasing (None: it holds on). Its pain events."""
        xy = self.amap.region_centre_mm(p.region)
        hold = p.hold_s
        total = np.concatenate([_profile(p, hold, RATE_HZ), np.zeros(int(gap_s * RATE_HZ))])
        moderate = self.config.teaching.levels[1]
        if react_s is not None and self._could_hurt(xy, p.force_n, moderate):
            # A trial run, then back to the state before it (the objects replace their state arrays
            # rather than change them in place; the latches are copied).
            saved = (copy.copy(self.pipeline), copy.copy(self.model), copy.copy(self.levels))
            saved[2].latched = self.levels.latched.copy()
            tried = self._run(total, xy, commit=False)
            self.pipeline, self.model, self.levels = saved
            hit = [e for e in tried if e["pain"] >= moderate - 1e-9]
            if hit:
                t_release = float(hit[0]["t_s"]) - self.t + react_s
                hold = min(hold, max(t_release - p.rise_s, 0.0))
                p = dataclasses.replace(p, release_s=min(p.release_s, 0.3))  # easing off: a prompt release
                total = np.concatenate([_profile(p, hold, RATE_HZ), np.zeros(int(gap_s * RATE_HZ))])
        return self._run(total, xy, commit=True)

    def debrief(self, conclusion: Conclusion | None) -> Debrief:
        t, f, cop, region, pain, felt = (np.concatenate([fr[k] for fr in self.frames]) for k in range(6))
        frames = ExamFrames(t, f, cop, region, pain, felt)
        return compute_debrief(self.case, frames, self.events, conclusion=conclusion, config=self.config.teaching,
                               duration_s=self.t, sign_records=self.sign_records, asked_s=self.asks)


def sit_exam(config: Config, case: Case, amap: AbdomenMap, s: Skills, rng: random.Random) -> Debrief:
    """A trainee of these skills examines the case: a light pass, a deep pass, a conclusion."""
    exam = SimulatedExam(config, case, amap)
    c = config.teaching
    mild = c.levels[0]
    order = away_order(case, amap) if rng.random() < s.order else rng.sample(list(REGIONS), len(REGIONS))
    hurt: set[str] = set()
    touched: set[str] = set()
    if rng.random() < s.order:  # a systematic examiner asks where it hurts first
        exam.ask()
    for r in order:
        if rng.random() < s.coverage:
            react = s.latency_s if rng.random() < s.response else None
            evs = exam.press(_press(rng, s, r, s.light_n), react, rng.uniform(*GAP_S))
            touched.add(r)
            if any(e["pain"] >= mild and e.get("cause") != "referred" for e in evs):
                hurt.add(r)
    gentle = rng.random() < s.gentle_tests
    if not (gentle and len(hurt) >= 5):  # obvious generalised tenderness: light palpation is enough
        for r in order:
            if rng.random() >= s.coverage or (gentle and r in hurt):
                continue
            react = s.latency_s if rng.random() < s.response else None
            fast = not gentle and r in hurt and rng.random() < 0.5  # a rebound test by rapid release
            evs = exam.press(_press(rng, s, r, s.deep_n, fast_release=fast), react, rng.uniform(*GAP_S))
            touched.add(r)
            if any(e["pain"] >= mild and e.get("cause") != "referred" for e in evs):
                hurt.add(r)
        if hurt and not gentle and rng.random() < 0.5:  # "does it still hurt here?": again and again
            again = rng.choice(sorted(hurt))
            for _ in range(rng.randint(2, 3)):
                exam.press(_press(rng, s, again, s.light_n), None, rng.uniform(*GAP_S))
    return exam.debrief(conclude(case, exam.events, touched, s, rng))


def conclude(case: Case, events: list[dict[str, Any]], touched: set[str], s: Skills,
             rng: random.Random) -> Conclusion:
    """The right conclusion with the trainee's accuracy (less if the tender area was never
    touched); else a plausible mistake. Signs found are named with the trainee's habit."""
    right = truth(case.tender_regions)
    p = s.accuracy if (not case.tender_regions or set(case.tender_regions) & touched) else s.accuracy * 0.3
    if rng.random() < p:
        said = right
    elif right.kind == "generalised":
        felt = [e["felt_in"] for e in events if e.get("felt_in")]
        said = Conclusion("regions", (max(set(felt), key=felt.count) if felt else rng.choice(REGIONS),))
    elif right.kind == "none":
        said = Conclusion("regions", (rng.choice(REGIONS),))
    else:
        near = sorted(neighbourhood(right.regions) - set(right.regions))
        said = Conclusion("none") if rng.random() < 0.3 else Conclusion("regions", (rng.choice(near),))
    found = {e["sign"] for e in events if e.get("sign")}
    named = {sign for sign in found if rng.random() < s.signs}
    if rng.random() < (1.0 - s.signs) * 0.3:
        named.add(rng.choice(sorted(SIGNS)))
    return dataclasses.replace(said, signs=tuple(x for x in SIGNS if x in named))


def exam_record(d: Debrief) -> dict[str, Any]:
    """What the cohort keeps of a debrief (the psychometrics' input)."""
    return {"verdict": d.verdict, "score": d.score, "correct": d.answer["correct"],
            "checklist": [{k: i[k] for k in ("id", "passed", "critical", "credit")} for i in d.checklist]}


def run_cohort(config: Config, cases: list[Case], novices: int, experts: int, seed: int):
    """Yields one record per trainee and case: trainee id, group, skills, case, the exam's record."""
    amap = AbdomenMap.from_config(config.teaching.abdomen)
    rng = np.random.default_rng(seed)
    people = [("novice", i) for i in range(novices)] + [("expert", i) for i in range(experts)]
    for group, i in people:
        skills = draw_skills(group, rng)
        tid = f"{group}-{i:04d}"
        for k, case in enumerate(cases):
            r = random.Random(f"{seed}/{tid}/{case.name}")  # each exam reproducible on its own
            yield {"trainee": tid, "group": group, "skills": dataclasses.asdict(skills), "case": case.name,
                   **exam_record(sit_exam(config, case, amap, skills, r))}
