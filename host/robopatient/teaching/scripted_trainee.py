"""Scripted trainees for tests and demos: a list of timed presses at positions, and an answer.

- `systematic`: as taught (TEACHING.md): all nine regions lightly, starting farthest from the
  pain and the tender area last; then deeply, in the same order, except where light palpation
  already hurt, and not at all when the whole abdomen is tender; a deep press that would hurt is
  brief (the examiner eases off as the face reacts); no rapid release (rebound is not tested);
  asks where it hurts first, and ends with the gentle tests the case calls for (a cough, taps
  over the tender area, Murphy's manoeuvre on the left then the right); concludes with the tender
  regions and the signs its presses and tests elicit;
- `careless`: deep at once, the tender area first, too hard, a few regions only;
- `random`: presses at random places and forces (seeded); a random answer;
- a TOML file of presses::

      answer = "right_iliac"          # "none", a region, a list of regions, or "generalised"
      signs = ["rovsing"]             # optional: the signs elicited (conclusion.SIGNS)
      ask_first = true                # optional: asks where it hurts before touching
      [[press]]
      region = "epigastric"           # or x_mm/y_mm (plate mm), u/v (body coordinates), or
                                      # landmark = "right_costal_mcl" (abdomen.LANDMARKS)
      force_n = 8.0
      start_s = 0.5                   # optional: default right after the previous item
      rise_s = 0.4                    # optional, as hold_s, release_s, gap_s
      inspire = true                  # optional: asks the patient to breathe in as the hold begins
      [[tap]]                         # light quick taps (percussion), placed like a press
      region = "right_iliac"
      count = 4                       # optional (3), as force_n (5 N), interval_s (0.35 s)
      [[cough]]                       # asks the patient to cough, in the sequence like a press
      gap_s = 2.0                     # optional: time to watch the response (2 s)

  Items run in the order the file lists them. Any other key is refused, naming the key.

`poll(engine)` drives an exam on the emulator: after the tare it puts the presses on the plate
(the emulator's profile) and begins, says done after the last press, then answers.
"""

from __future__ import annotations

import random as _random
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robopatient import files
from robopatient.config import PlateConfig
from robopatient.errors import InputError, RobopatientError
from robopatient.sources.emulator.profiles import Presses, press_at
from robopatient.teaching.abdomen import LANDMARKS, REGIONS, AbdomenMap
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


TAP = {"rise_s": 0.04, "hold_s": 0.02, "release_s": 0.06}  # a light quick tap, ~0.1 s in all
COUGH_WATCH_S = 2.0  # after asking for a cough, time to watch the response


@dataclass
class ScriptedTrainee:
    name: str
    presses: list[ScriptPress]
    answer: Conclusion
    answer_delay_s: float = 0.8
    done_delay_s: float = 0.4
    actions: list[tuple[float, str]] = field(default_factory=list)  # (script time, inspire | cough)
    ask_first: bool = False
    _phase: str = field(default="wait", repr=False)
    _t_done: float = field(default=0.0, repr=False)
    _next_action: int = field(default=0, repr=False)
    _end_s: float = field(default=0.0, repr=False)  # end_s, taken once when the script starts

    @property
    def end_s(self) -> float:
        return max([p.end_s for p in self.presses] + [t + COUGH_WATCH_S for t, kind in self.actions if kind == "cough"]
                   + [t for t, _ in self.actions], default=0.0)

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
            self._end_s = self.end_s  # once: recomputed at every poll it made an exam quadratic in presses
            engine.begin()
            if self.ask_first:
                engine.ask()
            self._phase = "pressing"
            return
        if self._phase == "pressing" and engine.state == ExamState.EXAMINING:
            while self._next_action < len(self.actions) and self.actions[self._next_action][0] <= engine.t_s:
                getattr(engine, self.actions[self._next_action][1])()
                self._next_action += 1
        if self._phase == "pressing" and engine.state == ExamState.EXAMINING \
                and engine.t_s >= self._end_s + self.done_delay_s:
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
    return float(frames.pain[0]) - model.rest_pain, model.term_causes[term] if term >= 0 else ""


def systematic(case: Case, amap: AbdomenMap, light_n: float = 10.0, deep_n: float = 28.0,
               mild: float = 20.0, moderate: float = 45.0, gentle: bool = True) -> ScriptedTrainee:
    """`gentle` False: palpation only (no cough, taps or Murphy's manoeuvre after it)."""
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
    presses = _sequence(steps)
    actions, signs_tested = gentle_tests(case, amap, presses) if gentle else ([], set())
    signs |= signs_tested & set(case.signs)  # what the tests find, named as found
    answer = _answer_for(case)
    return ScriptedTrainee("systematic", presses, Conclusion(answer.kind, answer.regions, tuple(sorted(signs))),
                           actions=actions, ask_first=True)


def gentle_tests(case: Case, amap: AbdomenMap, presses: list[ScriptPress],
                 murphy_n: float = 15.0) -> tuple[list[tuple[float, str]], set[str]]:
    """After palpation, the tests the case calls for (appended to `presses`): a cough and taps
    over the tender area where peritonism is suspected, Murphy's manoeuvre (left, then right)
    when the right upper quadrant is tender. Returns the requests and the signs tested; a light
    press over a guarded area tests guarding on the way."""
    t = (presses[-1].end_s if presses else 0.0) + 0.5
    actions: list[tuple[float, str]] = []
    signs = set(case.signs) & {"guarding"}
    generalised = len(case.tender_regions) == len(REGIONS)
    if "cough" in case.signs or generalised:
        actions.append((t, "cough"))
        t += COUGH_WATCH_S
        signs.add("cough")
    if "percussion" in case.signs or generalised:  # one light tap: it hurts, that is the sign
        where = case.tender_regions[-1] if case.tender_regions else "umbilical"
        presses.append(ScriptPress(t, *amap.region_centre_mm(where), 5.0, **TAP))
        t = presses[-1].end_s + 0.3
        signs.add("percussion")
    if "murphy" in case.signs or (not generalised and "right_hypochondrium" in case.tender_regions):
        for side in ("left_costal_mcl", "right_costal_mcl"):
            # held through the breath; let go soon after a catch (about 1 s into the breath at 15 N)
            presses.append(ScriptPress(t, *amap.landmark_mm(side), murphy_n, 0.5, 1.6, 0.5))
            actions.append((t + 0.5, "inspire"))
            t = presses[-1].end_s + 0.4
        signs.add("murphy")
    return actions, signs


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


_PLACE_KEYS = {"region", "x_mm", "y_mm", "u", "v", "landmark"}
_ITEM_KEYS = {
    "press": _PLACE_KEYS | {"force_n", "start_s", "rise_s", "hold_s", "release_s", "gap_s", "inspire"},
    "tap": _PLACE_KEYS | {"count", "force_n", "interval_s", "start_s", "gap_s"},
    "cough": {"start_s", "gap_s"},
}
_TOP_KEYS = {"answer", "signs", "ask_first", *_ITEM_KEYS}
# Presses and taps a file may hold: 2000 presses are over an hour of examining, far beyond any
# real exam (which teaching.max_duration_s ends anyway). The cap bounds the file, not a cost: an
# exam's time per frame no longer grows with its script (tests/faults/test_hostile_files.py
# measures 50 000 presses against 2000).
MAX_PRESSES = 2000
_HEADER = re.compile(r"^\s*\[\[\s*(press|tap|cough)\s*\]\]", re.MULTILINE)


def _fail(path: Path, key: str, message: str) -> TraineeError:
    return TraineeError(f"{path}: {key}: {message}")


def _place(d: dict, path: Path, where: str, amap: AbdomenMap) -> tuple[float, float]:
    if "region" in d:
        if d["region"] not in REGIONS:
            raise _fail(path, f"{where}.region", f"{d['region']!r} is not a region; allowed: {', '.join(REGIONS)}")
        return amap.region_centre_mm(d["region"])
    if "landmark" in d:
        if d["landmark"] not in LANDMARKS:
            raise _fail(path, f"{where}.landmark", f"{d['landmark']!r} is not a landmark; allowed: "
                                                   f"{', '.join(LANDMARKS)}")
        return amap.landmark_mm(d["landmark"])
    if "u" in d or "v" in d:
        return amap.to_plate(_num(d, "u", path, where, hi=1.0), _num(d, "v", path, where, hi=1.0))
    return _num(d, "x_mm", path, where, lo=-1000, hi=1000), _num(d, "y_mm", path, where, lo=-1000, hi=1000)


def _order(text: str, data: dict, path: Path) -> list[tuple[str, int]]:
    """(kind, index) of each [[press]], [[tap]] and [[cough]] in the order the file lists them
    (TOML keeps each array's order, not the order between arrays: the headers say it)."""
    kinds = _HEADER.findall(text)
    if any(kinds.count(k) != len(data.get(k, [])) for k in _ITEM_KEYS):  # e.g. inline arrays of tables
        return [(k, i) for k in _ITEM_KEYS for i in range(len(data.get(k, [])))]
    seen: dict[str, int] = {}
    out = []
    for k in kinds:
        out.append((k, seen.get(k, 0)))
        seen[k] = seen.get(k, 0) + 1
    return out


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
    for key in data:
        if key not in _TOP_KEYS:
            raise _fail(path, key, f"unknown key; allowed keys: {', '.join(sorted(_TOP_KEYS))}")
    try:
        answer = Conclusion.parse(data.get("answer", "none"), data.get("signs", ()))
    except ConclusionError as exc:
        raise TraineeError(f"{path}: {exc}") from None
    ask_first = data.get("ask_first", False)
    if not isinstance(ask_first, bool):
        raise _fail(path, "ask_first", f"expected true or false, got {ask_first!r}")
    for kind in _ITEM_KEYS:
        items = data.get(kind, [])
        if not isinstance(items, list) or not all(isinstance(d, dict) for d in items):
            raise _fail(path, kind, f"expected [[{kind}]] tables")
        for i, d in enumerate(items):
            for key in d:
                if key not in _ITEM_KEYS[kind]:
                    raise _fail(path, f"{kind}[{i}].{key}", "unknown key; allowed keys: "
                                                          f"{', '.join(sorted(_ITEM_KEYS[kind]))}")
    order = _order(text, data, path)
    if not order:
        raise _fail(path, "press", "expected at least one [[press]], [[tap]] or [[cough]] table")
    if len(order) > MAX_PRESSES:
        raise _fail(path, "press", f"{len(order)} items, more than the {MAX_PRESSES} a trainee file may hold")
    presses: list[ScriptPress] = []
    actions: list[tuple[float, str]] = []
    t = 0.5
    for kind, i in order:
        d, where = data[kind][i], f"{kind}[{i}]"
        start = _num(d, "start_s", path, where, t)
        if kind == "cough":
            actions.append((start, "cough"))
            t = start + _num(d, "gap_s", path, where, COUGH_WATCH_S, 0, 600)
            continue
        x, y = _place(d, path, where, amap)
        if kind == "tap":
            count = d.get("count", 3)
            if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 100:
                raise _fail(path, f"{where}.count", f"expected a whole number from 1 to 100, got {count!r}")
            force = _num(d, "force_n", path, where, 5.0, hi=500.0)
            interval = _num(d, "interval_s", path, where, 0.35, 0.15, 10)
            for k in range(count):
                presses.append(ScriptPress(start + k * interval, x, y, force, **TAP))
            t = presses[-1].end_s + _num(d, "gap_s", path, where, 0.3, 0, 600)
            continue
        inspire = d.get("inspire", False)
        if not isinstance(inspire, bool):
            raise _fail(path, f"{where}.inspire", f"expected true or false, got {inspire!r}")
        p = ScriptPress(start, x, y, _num(d, "force_n", path, where, hi=500.0),
                        _num(d, "rise_s", path, where, 0.4, 0.01, 60), _num(d, "hold_s", path, where, 0.9, 0, 600),
                        _num(d, "release_s", path, where, 0.5, 0.01, 60))
        presses.append(p)
        if inspire:
            actions.append((p.start_s + p.rise_s, "inspire"))
        t = p.end_s + _num(d, "gap_s", path, where, 0.3, 0, 600)
    actions.sort()
    return ScriptedTrainee(path.stem, presses, answer, actions=actions, ask_first=ask_first)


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
