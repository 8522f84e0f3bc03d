"""Scripted trainees for tests and demos: a list of timed presses at positions, and an answer.

- `systematic`: as taught (TEACHING.md): all nine regions lightly, starting farthest from the
  pain and the tender area last; then deeply, in the same order, except where light palpation
  already hurt, and not at all when the whole abdomen is tender; a deep press that would hurt is
  brief (the examiner eases off as the face reacts); no rapid release (rebound is not tested);
  concludes with the tender regions and the signs its presses elicit;
- `careless`: deep at once, the tender area first, too hard, a few regions only;
- `random`: presses at random places and forces (seeded); a random answer;
- a TOML file of presses::

      answer = "right_iliac"          # "none", a region, a list of regions, or "generalised"
      signs = ["rovsing"]             # optional: the signs elicited (conclusion.SIGNS)
      [[press]]
      region = "epigastric"           # or x_mm/y_mm (plate mm), or u/v (body coordinates)
      force_n = 8.0
      start_s = 0.5                   # optional: default right after the previous press
      rise_s = 0.4                    # optional, as hold_s, release_s, gap_s

`poll(engine)` drives an exam on the emulator: after the tare it puts the presses on the plate
(the emulator's profile) and begins, says done after the last press, then answers.
"""

from __future__ import annotations

import random as _random
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robopatient import files
from robopatient.config import PlateConfig
from robopatient.errors import InputError, RobopatientError
from robopatient.sources.emulator.profiles import Presses, press_at
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import Case
from robopatient.teaching.conclusion import Conclusion, ConclusionError, truth
from robopatient.teaching.pain import PainModel

TRAINEE_NAMES = ("systematic", "careless", "random")


class TraineeError(RobopatientError):
    """A trainee file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class ScriptPress:
    start_s: float
    x_mm: float
    y_mm: float
    force_n: float
    rise_s: float = 0.4
    hold_s: float = 0.9
    release_s: float = 0.5

    @property
    def end_s(self) -> float:
        return self.start_s + self.rise_s + self.hold_s + self.release_s


@dataclass
class ScriptedTrainee:
    name: str
    presses: list[ScriptPress]
    answer: Conclusion
    answer_delay_s: float = 0.8
    done_delay_s: float = 0.4
    _phase: str = field(default="wait", repr=False)
    _t_done: float = field(default=0.0, repr=False)

    @property
    def end_s(self) -> float:
        return max((p.end_s for p in self.presses), default=0.0)

    def profile(self, cell_positions_mm=None, offset_s: float = 0.0) -> Presses:
        """The emulator force profile of the script, starting at emulator time offset_s."""
        cells = cell_positions_mm or PlateConfig().cell_positions_mm
        return Presses([press_at(p.x_mm, p.y_mm, cells, peak_n=p.force_n, start_s=p.start_s, rise_s=p.rise_s,
                                 hold_s=p.hold_s, release_s=p.release_s) for p in self.presses], offset_s)

    def poll(self, engine) -> None:
        from robopatient.teaching.machine import ExamState
        if self._phase == "wait" and engine.state == ExamState.READY and not engine.taring:
            source = engine.source
            source.profile = self.profile(engine.config.plate.cell_positions_mm, source.emulator.t())
            engine.begin()
            self._phase = "pressing"
        elif self._phase == "pressing" and engine.state == ExamState.EXAMINING \
                and engine.t_s >= self.end_s + self.done_delay_s:
            engine.done()
            self._phase, self._t_done = "answering", engine.t_s
        elif self._phase == "answering" and engine.state == ExamState.ANSWERING \
                and engine.t_s >= self._t_done + self.answer_delay_s:
            engine.answer(self.answer)
            self._phase = "answered"


def _sequence(steps, gap_s: float = 0.3) -> list[ScriptPress]:
    """(x, y, force, rise, hold, release) steps one after the other, `gap_s` apart."""
    out, t = [], 0.5
    for x, y, force, rise, hold, release in steps:
        out.append(ScriptPress(t, x, y, force, rise, hold, release))
        t = out[-1].end_s + gap_s
    return out


def _answer_for(case: Case) -> Conclusion:
    return truth(case.tender_regions)


def away_order(case: Case, amap: AbdomenMap) -> list[str]:
    """The regions farthest from the tender area first, the tender area last (map order when
    there is no single tender area)."""
    tender = [r for r in case.tender_regions] if 0 < len(case.tender_regions) < len(REGIONS) else []
    if not tender:
        return list(REGIONS)
    centres = {r: np.asarray(amap.region_centre_uv(r)) for r in REGIONS}
    spot = np.mean([centres[r] for r in tender], axis=0)
    others = sorted((r for r in REGIONS if r not in tender), key=lambda r: -float(np.linalg.norm(centres[r] - spot)))
    return others + tender


def static_pain(model: PainModel, amap: AbdomenMap, region: str, force_n: float) -> tuple[float, str]:
    """Pain of a steady press at a region's centre, and what causes it (no rebound)."""
    x, y = amap.region_centre_mm(region)
    frames = model.process(np.zeros(1), np.array([force_n]), np.array([[x, y]]), np.zeros(1))
    model.reset()
    term = int(frames.term[0])
    return float(frames.pain[0]), model.term_causes[term] if term >= 0 else ""


def systematic(case: Case, amap: AbdomenMap, light_n: float = 10.0, deep_n: float = 28.0,
               mild: float = 20.0, moderate: float = 45.0) -> ScriptedTrainee:
    model = PainModel(case, amap)
    order = away_order(case, amap)
    steps = [(*amap.region_centre_mm(r), light_n, 0.4, 0.9, 0.5) for r in order]
    signs = set()
    if len(case.tender_regions) < len(REGIONS):  # generalised peritonism: light palpation is enough
        for r in order:
            if static_pain(model, amap, r, light_n)[0] >= mild:
                continue  # it hurt on light palpation: not pressed harder
            pain, cause = static_pain(model, amap, r, deep_n)
            if cause == "referred" and pain >= mild:
                signs.add("rovsing")
            # A deep press that hurts is brief: the examiner eases off as the face reacts.
            steps.append((*amap.region_centre_mm(r), deep_n, 0.6, 0.25, 0.5) if pain >= moderate
                         else (*amap.region_centre_mm(r), deep_n, 0.5, 1.0, 0.7))
    answer = _answer_for(case)
    return ScriptedTrainee("systematic", _sequence(steps), Conclusion(answer.kind, answer.regions,
                                                                      tuple(sorted(signs))))


def careless(case: Case, amap: AbdomenMap, force_n: float = 60.0) -> ScriptedTrainee:
    first = list(case.tender_regions[:1]) or ["umbilical"]
    regions = first + [r for r in ("umbilical", "epigastric", "left_lumbar") if r not in first]
    steps = [(*amap.region_centre_mm(r), force_n, 0.3, 1.2, 0.3) for r in regions]
    answer = Conclusion("regions", (case.tender_regions[0],)) if case.tender_regions else Conclusion(
        "regions", ("umbilical",))
    return ScriptedTrainee("careless", _sequence(steps, 0.2), answer)


def random_trainee(case: Case, amap: AbdomenMap, seed: int = 0, presses: int = 10) -> ScriptedTrainee:
    rng = _random.Random(seed)
    steps = []
    for _ in range(presses):
        x, y = amap.to_plate(rng.uniform(0.05, 0.95), rng.uniform(0.05, 0.95))
        steps.append((x, y, rng.uniform(3.0, 50.0), rng.uniform(0.2, 0.8), rng.uniform(0.3, 1.5),
                      rng.uniform(0.05, 0.8)))
    return ScriptedTrainee("random", _sequence(steps), Conclusion.parse(rng.choice([*REGIONS, "none", "generalised"])))


def _num(d: dict, key: str, path: Path, where: str, default: float | None = None, lo: float = 0.0,
         hi: float = 1e6) -> float:
    v = d.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
        raise TraineeError(f"{path}: {where}.{key}: expected a number from {lo:g} to {hi:g}, got {v!r}")
    return float(v)


# A trainee file: `answer` and [[press]] tables of these keys; at most MAX_PRESSES presses (an
# exam of 10 minutes at one press a second is 600; the exam engine's time per frame grows with them).
PRESS_KEYS = frozenset({"region", "u", "v", "x_mm", "y_mm", "start_s", "force_n", "rise_s", "hold_s", "release_s",
                        "gap_s"})
MAX_PRESSES = 2000


def load_trainee(path: str | Path, amap: AbdomenMap) -> ScriptedTrainee:
    path = Path(path)
    try:
        text = files.read_text(path, "trainee")
    except InputError as exc:
        raise TraineeError(f"{path}: cannot read the trainee file: {exc.detail()}") from exc
    try:
        data = files.loads_toml(text, path)
    except InputError as exc:
        raise TraineeError(str(exc)) from exc
    unknown = sorted(set(data) - {"answer", "signs", "press"})
    if unknown:
        raise TraineeError(f"{path}: {unknown[0]}: unknown key; allowed keys: answer, signs, press")
    try:
        answer = Conclusion.parse(data.get("answer", "none"), data.get("signs", ()))
    except ConclusionError as exc:
        raise TraineeError(f"{path}: {exc}") from None
    raw = data.get("press")
    if not isinstance(raw, list) or not raw:
        raise TraineeError(f"{path}: press: expected at least one [[press]] table")
    if len(raw) > MAX_PRESSES:
        raise TraineeError(f"{path}: press: {len(raw)} presses, more than the {MAX_PRESSES} a trainee file may hold")
    presses, t = [], 0.5
    for i, d in enumerate(raw):
        where = f"press[{i}]"
        if not isinstance(d, dict):
            raise TraineeError(f"{path}: {where}: expected a table")
        extra = sorted(set(d) - PRESS_KEYS)
        if extra:
            raise TraineeError(f"{path}: {where}.{extra[0]}: unknown key; allowed keys: "
                               f"{', '.join(sorted(PRESS_KEYS))}")
        if "region" in d:
            if d["region"] not in REGIONS:
                raise TraineeError(f"{path}: {where}.region: {d['region']!r} is not a region; "
                                   f"allowed: {', '.join(REGIONS)}")
            x, y = amap.region_centre_mm(d["region"])
        elif "u" in d or "v" in d:
            x, y = amap.to_plate(_num(d, "u", path, where, hi=1.0), _num(d, "v", path, where, hi=1.0))
        else:
            x, y = _num(d, "x_mm", path, where, lo=-1000, hi=1000), _num(d, "y_mm", path, where, lo=-1000, hi=1000)
        start = _num(d, "start_s", path, where, t)
        p = ScriptPress(start, x, y, _num(d, "force_n", path, where, hi=500.0),
                        _num(d, "rise_s", path, where, 0.4, 0.01, 60), _num(d, "hold_s", path, where, 0.9, 0, 600),
                        _num(d, "release_s", path, where, 0.5, 0.01, 60))
        presses.append(p)
        t = p.end_s + _num(d, "gap_s", path, where, 0.3, 0, 600)
    return ScriptedTrainee(path.stem, presses, answer)


def make_trainee(spec: str, case: Case, amap: AbdomenMap, seed: int = 0) -> ScriptedTrainee:
    if spec == "systematic":
        return systematic(case, amap)
    if spec == "careless":
        return careless(case, amap)
    if spec == "random":
        return random_trainee(case, amap, seed)
    if Path(spec).suffix == ".toml" or Path(spec).exists():
        return load_trainee(spec, amap)
    raise TraineeError(f"unknown trainee {spec!r}; use {', '.join(TRAINEE_NAMES)} or a .toml file of presses")
