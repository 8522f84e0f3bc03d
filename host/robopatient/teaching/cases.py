"""Clinical cases as data: one TOML file per case (shipped in robopatient/data/cases/).

A case file (every number a lab may tune; see the shipped files for commented examples)::

    name = "appendicitis"                 # lower-case letters, digits, _ and -
    title = "Acute appendicitis"
    summary = "one line for the instructor"

    [abdomen]                             # optional whole-abdomen term
    threshold_n = 40.0                    # any press above this hurts ...
    gain = 2.0                            # ... by gain pain points per N above it
    tender = false                        # true: every region counts as tender (answer, order)

    [[site]]                              # a tender site (any number)
    name = "mcburney"
    region = "right_iliac"                # its clinical region (the answer, the order)
    centre_mm = [-60.0, 53.0]             # optional; body mm (see abdomen.py); default: region centre
    spread_mm = [22.0, 22.0]              # across, along the body
    onset_n = 3.0                         # starts to hurt above this force
    gain = 5.0                            # pain points per N above onset, at the centre

    [rebound]                             # optional rebound tenderness
    site = "mcburney"                     # near this site; or everywhere = true
    min_force_n = 15.0                    # a deep press of at least this ...
    rate_n_per_s = 150.0                  # ... released faster than this (dF/dt < -rate)
    near_spreads = 1.5                    # "near": within this many spreads of the site
    memory_s = 1.5                        # the release must follow the deep press within this
    pain = 95.0                           # pain of the rebound, decaying with ...
    decay_s = 0.8

    [[referred]]                          # optional referred tenderness (Rovsing's sign)
    name = "rovsing"
    region = "left_iliac"                 # where pressing it hurts (centre_mm optional, as a site)
    spread_mm = [25.0, 25.0]
    onset_n = 10.0
    gain = 2.0
    felt_at = "mcburney"                  # the site the pain is felt at

Signs and the rest of the patient (each sign table may say what it `models` and cite its `source`)::

    source = "Macleod's Clinical Examination; ..."   # where the case's findings come from
    judgement = ["onset 3 N ...", "..."]   # the numbers that are a judgement call, and why

    [history]                             # optional: shown at the start of the exam
    age = 24
    sex = "male"                          # female, male
    complaint = "pain in the right lower abdomen"
    duration = "18 hours"
    points_to = ["right_iliac"]           # where the patient points when asked (regions)
    says = "It started round my belly button and moved down here."

    [[site]]
    landmark = "right_costal_mcl"         # instead of centre_mm: a point of the map (abdomen.py)
    [site.inspiration]                    # Murphy's sign: breathing in with a hand held here hurts
    min_force_n = 8.0                     # the resting hand presses at least this ...
    gain = 8.0                            # ... pain points per N above it at full inspiration
    catch_pain = 40.0                     # the breath stops (the catch) when that pain reaches this
    [site.cough]                          # cough tenderness: a cough hurts here, no press needed
    pain = 55.0
    decay_s = 1.5
    [site.percussion]                     # percussion tenderness: light quick taps here hurt
    pain = 45.0
    decay_s = 1.0
    [site.guarding]                       # voluntary guarding: the patient tenses at a light touch
    onset_n = 2.0                         # from this force ...
    pain = 35.0                           # ... a pain (at the centre) that the face shows at once

    [abdomen]                             # optional growth: the threshold falls over the exam
    threshold_end_n = 12.0                # (a spreading peritonism) ...
    grow_s = 120.0                        # ... reaching this after this long
    [abdomen.cough]                       # and cough / percussion tenderness everywhere
    [abdomen.percussion]

    [rest]                                # pain at rest, pressed or not (out of proportion)
    pain = 30.0
    region = "umbilical"

`load_case` refuses anything else with a `CaseError` naming the file, the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import random
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import files
from robopatient.errors import InputError, RobopatientError
from robopatient.teaching.abdomen import LANDMARKS, REGIONS

SCHEMA = "robopatient.case/1"
NAME_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_-]*$")


class CaseError(RobopatientError):
    """A case file that cannot be used; the message names the file, the key and what is allowed."""

    def __init__(self, path: str | Path, key: str, message: str):
        self.path, self.key = Path(path), key
        super().__init__(f"{path}: {key}: {message}" if key else f"{path}: {message}")


# The signs a case can model, as `teach cases` names them.
SIGN_NAMES = ("murphy", "rebound", "rovsing", "cough", "percussion", "guarding")


@dataclass(frozen=True)
class Inspiration:
    """Murphy's sign: breathing in while a hand rests here hurts, and the breath stops."""

    min_force_n: float
    gain: float
    catch_pain: float
    models: str = ""
    source: str = ""


@dataclass(frozen=True)
class Response:
    """Cough or percussion tenderness: a short pain after the cough, or after a tap here."""

    pain: float
    decay_s: float
    models: str = ""
    source: str = ""


@dataclass(frozen=True)
class Guarding:
    """Voluntary guarding: from a light touch the patient tenses and grimaces."""

    onset_n: float
    pain: float
    models: str = ""
    source: str = ""


@dataclass(frozen=True)
class Site:
    name: str
    region: str
    centre_mm: tuple[float, float] | None  # body mm; None: the region's centre (or the landmark)
    spread_mm: tuple[float, float]
    onset_n: float
    gain: float
    landmark: str | None = None  # a point of the map (abdomen.LANDMARKS), instead of centre_mm
    inspiration: Inspiration | None = None
    cough: Response | None = None
    percussion: Response | None = None
    guarding: Guarding | None = None


@dataclass(frozen=True)
class Rebound:
    site: str | None  # None: everywhere
    min_force_n: float
    rate_n_per_s: float
    near_spreads: float
    memory_s: float
    pain: float
    decay_s: float
    models: str = ""
    source: str = ""


@dataclass(frozen=True)
class Referred:
    name: str
    region: str
    centre_mm: tuple[float, float] | None
    spread_mm: tuple[float, float]
    onset_n: float
    gain: float
    felt_at: str  # a site name
    models: str = ""
    source: str = ""


@dataclass(frozen=True)
class WholeAbdomen:
    threshold_n: float
    gain: float
    tender: bool
    threshold_end_n: float | None = None  # the threshold falls to this over grow_s (spreading)
    grow_s: float = 0.0
    cough: Response | None = None  # felt where the hand is, or all over
    percussion: Response | None = None

    def threshold_at(self, t_s):
        """The threshold at exam time t_s (scalar or array)."""
        if self.threshold_end_n is None or self.grow_s <= 0:
            return self.threshold_n
        k = np.clip(np.asarray(t_s, dtype=float) / self.grow_s, 0.0, 1.0)
        return self.threshold_n + (self.threshold_end_n - self.threshold_n) * k


@dataclass(frozen=True)
class RestPain:
    """Pain at rest whatever the hand does (mesenteric ischaemia: out of proportion)."""

    pain: float
    region: str
    models: str = ""
    source: str = ""


@dataclass(frozen=True)
class History:
    age: int
    sex: str
    complaint: str
    duration: str
    points_to: tuple[str, ...] = ()
    says: str = ""

    def text(self) -> str:
        return f"{self.age}-year-old {self.sex}: {self.complaint}, {self.duration}"


@dataclass(frozen=True)
class Case:
    name: str
    title: str
    summary: str
    sites: tuple[Site, ...] = ()
    rebound: Rebound | None = None
    referred: tuple[Referred, ...] = ()
    abdomen: WholeAbdomen | None = None
    file: str = ""  # the file it came from
    source: str = ""  # where its findings come from (a citation)
    judgement: tuple[str, ...] = ()  # its judgement calls
    history: History | None = None
    rest: RestPain | None = None

    @property
    def tender_regions(self) -> tuple[str, ...]:
        """Regions where the patient feels pain, in map order (all nine for a tender abdomen)."""
        if self.abdomen is not None and self.abdomen.tender:
            return REGIONS
        named = {s.region for s in self.sites}
        return tuple(r for r in REGIONS if r in named)

    def site(self, name: str) -> Site:
        return next(s for s in self.sites if s.name == name)

    @property
    def signs(self) -> tuple[str, ...]:
        """The signs this case models (names of SIGN_NAMES, in that order)."""
        have = {"rebound": self.rebound is not None, "rovsing": bool(self.referred),
                "murphy": any(s.inspiration for s in self.sites),
                "cough": any(s.cough for s in self.sites) or bool(self.abdomen and self.abdomen.cough),
                "percussion": any(s.percussion for s in self.sites)
                or bool(self.abdomen and self.abdomen.percussion),
                "guarding": any(s.guarding for s in self.sites)}
        return tuple(n for n in SIGN_NAMES if have[n])

    def sign_sources(self) -> list[tuple[str, str, str]]:
        """(sign, what it models, source) of each sign table of the case."""
        out: list[tuple[str, str, str]] = []
        for site in self.sites:
            for sign, table in (("murphy", site.inspiration), ("cough", site.cough),
                                ("percussion", site.percussion), ("guarding", site.guarding)):
                if table is not None:
                    out.append((f"{sign} ({site.name})", table.models, table.source))
        if self.rebound is not None:
            out.append(("rebound", self.rebound.models, self.rebound.source))
        for r in self.referred:
            out.append((f"rovsing ({r.name})", r.models, r.source))
        if self.abdomen is not None:
            for sign, resp in (("cough", self.abdomen.cough), ("percussion", self.abdomen.percussion)):
                if resp is not None:
                    out.append((f"{sign} (whole abdomen)", resp.models, resp.source))
        if self.rest is not None:
            out.append(("rest pain", self.rest.models, self.rest.source))
        return out

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# ------------------------------------------------------------------------ validation

_NUMBER_RANGES = {  # key -> (min, max)
    "threshold_n": (0.0, 200.0), "gain": (0.0, 100.0), "onset_n": (0.0, 200.0), "min_force_n": (0.0, 200.0),
    "rate_n_per_s": (1.0, 10_000.0), "near_spreads": (0.1, 10.0), "memory_s": (0.05, 30.0),
    "pain": (0.0, 100.0), "decay_s": (0.01, 30.0), "catch_pain": (1.0, 100.0), "threshold_end_n": (0.0, 200.0),
    "grow_s": (1.0, 7200.0),
}
_CITE = {"models", "source"}
_SITE_KEYS = {"name", "region", "centre_mm", "landmark", "spread_mm", "onset_n", "gain"}
_SITE_SIGNS = {"inspiration", "cough", "percussion", "guarding"}
_REFERRED_KEYS = _SITE_KEYS | {"felt_at"} | _CITE
_REBOUND_KEYS = {"site", "everywhere", "min_force_n", "rate_n_per_s", "near_spreads", "memory_s", "pain",
                 "decay_s"} | _CITE
_ABDOMEN_KEYS = {"threshold_n", "gain", "tender", "threshold_end_n", "grow_s", "cough", "percussion"}
_INSPIRATION_KEYS = {"min_force_n", "gain", "catch_pain"}
_RESPONSE_KEYS = {"pain", "decay_s"}
_GUARDING_KEYS = {"onset_n", "pain"}
_REST_KEYS = {"pain", "region"} | _CITE
_HISTORY_KEYS = {"age", "sex", "complaint", "duration", "points_to", "says"}
_TOP_KEYS = {"schema", "name", "title", "summary", "abdomen", "site", "rebound", "referred", "source",
             "judgement", "history", "rest"}
SEXES = ("female", "male")


class _Reader:
    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, message: str) -> CaseError:
        return CaseError(self.path, key, message)

    def table(self, data: Any, key: str, allowed: set[str], required: set[str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail(key, f"expected a table, got {type(data).__name__}")
        for k in data:
            if k not in allowed:
                raise self.fail(f"{key}.{k}" if key else k, f"unknown key; allowed keys: {', '.join(sorted(allowed))}")
        for k in sorted(required):
            if k not in data:
                raise self.fail(f"{key}.{k}" if key else k, "missing (required)")
        return data

    def text(self, data: dict, key: str, full: str, default: str | None = None) -> str:
        value = data.get(key, default)
        if not isinstance(value, str) or not value.strip():
            raise self.fail(full, f"expected a non-empty string, got {value!r}")
        return value

    def number(self, data: dict, key: str, full: str) -> float:
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(full, f"expected a number, got {value!r}")
        lo, hi = _NUMBER_RANGES[key]
        if not lo <= value <= hi:  # also refuses NaN
            raise self.fail(full, f"{value!r} is out of range; allowed {lo:g} to {hi:g}")
        return float(value)

    def cite(self, data: dict, key: str) -> tuple[str, str]:
        """The optional `models` and `source` texts of a sign table."""
        models, source = (self.text(data, k, f"{key}.{k}") if k in data else "" for k in ("models", "source"))
        return models, source

    def pair(self, data: dict, key: str, full: str, lo: float, hi: float) -> tuple[float, float] | None:
        if key not in data:
            return None
        value = data[key]
        ok = (isinstance(value, list) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and lo <= v <= hi for v in value))
        if not ok:
            raise self.fail(full, f"expected two numbers between {lo:g} and {hi:g} mm, got {value!r}")
        return float(value[0]), float(value[1])

    def region(self, data: dict, full: str, key: str = "region") -> str:
        value = data[key]
        if value not in REGIONS:
            raise self.fail(full, f"{value!r} is not a region; allowed: {', '.join(REGIONS)}")
        return value

    def response(self, data: Any, key: str) -> Response:
        d = self.table(data, key, _RESPONSE_KEYS | _CITE, _RESPONSE_KEYS)
        return Response(self.number(d, "pain", f"{key}.pain"), self.number(d, "decay_s", f"{key}.decay_s"),
                        *self.cite(d, key))

    def site_signs(self, d: dict, key: str) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if "inspiration" in d:
            k = f"{key}.inspiration"
            t = self.table(d["inspiration"], k, _INSPIRATION_KEYS | _CITE, _INSPIRATION_KEYS)
            least, gain, catch = (self.number(t, n, f"{k}.{n}") for n in ("min_force_n", "gain", "catch_pain"))
            out["inspiration"] = Inspiration(least, gain, catch, *self.cite(t, k))
        for sign in ("cough", "percussion"):
            if sign in d:
                out[sign] = self.response(d[sign], f"{key}.{sign}")
        if "guarding" in d:
            k = f"{key}.guarding"
            t = self.table(d["guarding"], k, _GUARDING_KEYS | _CITE, _GUARDING_KEYS)
            out["guarding"] = Guarding(self.number(t, "onset_n", f"{k}.onset_n"), self.number(t, "pain", f"{k}.pain"),
                                       *self.cite(t, k))
        return out

    def site_like(self, data: Any, key: str, referred: bool) -> dict[str, Any]:
        keys = _REFERRED_KEYS if referred else _SITE_KEYS | _SITE_SIGNS
        required = (_SITE_KEYS - {"centre_mm", "landmark"}) | ({"felt_at"} if referred else set())
        d = self.table(data, key, keys, required)
        name = self.text(d, "name", f"{key}.name")
        if not NAME_PATTERN.fullmatch(name):
            raise self.fail(f"{key}.name", f"{name!r}: use lower-case letters, digits, _ and -")
        spread = self.pair(d, "spread_mm", f"{key}.spread_mm", 1.0, 1000.0)
        out = {"name": name, "region": self.region(d, f"{key}.region"),
               "centre_mm": self.pair(d, "centre_mm", f"{key}.centre_mm", -1000.0, 1000.0),
               "spread_mm": spread, "onset_n": self.number(d, "onset_n", f"{key}.onset_n"),
               "gain": self.number(d, "gain", f"{key}.gain")}
        if "landmark" in d:
            if d["landmark"] not in LANDMARKS:
                raise self.fail(f"{key}.landmark", f"{d['landmark']!r} is not a landmark; allowed: "
                                                   f"{', '.join(LANDMARKS)}")
            if out["centre_mm"] is not None:
                raise self.fail(f"{key}.landmark", "give either centre_mm or landmark, not both")
            out["landmark"] = d["landmark"]
        if referred:
            out["models"], out["source"] = self.cite(d, key)
        else:
            out.update(self.site_signs(d, key))
        return out

    def history(self, data: Any) -> History:
        d = self.table(data, "history", _HISTORY_KEYS, {"age", "sex", "complaint", "duration"})
        age = d["age"]
        if isinstance(age, bool) or not isinstance(age, int) or not 0 <= age <= 120:
            raise self.fail("history.age", f"expected whole years from 0 to 120, got {age!r}")
        if d["sex"] not in SEXES:
            raise self.fail("history.sex", f"{d['sex']!r} is not allowed; allowed: {', '.join(SEXES)}")
        points = d.get("points_to", [])
        if not isinstance(points, list) or not all(p in REGIONS for p in points):
            raise self.fail("history.points_to", f"expected a list of regions ({', '.join(REGIONS)}), got {points!r}")
        says = self.text(d, "says", "history.says") if "says" in d else ""
        return History(age, d["sex"], self.text(d, "complaint", "history.complaint"),
                       self.text(d, "duration", "history.duration"), tuple(points), says)

    def abdomen(self, data: Any) -> WholeAbdomen:
        a = self.table(data, "abdomen", _ABDOMEN_KEYS, {"threshold_n", "gain"})
        tender = a.get("tender", False)
        if not isinstance(tender, bool):
            raise self.fail("abdomen.tender", f"expected true or false, got {tender!r}")
        if ("threshold_end_n" in a) != ("grow_s" in a):
            raise self.fail("abdomen.grow_s" if "threshold_end_n" in a else "abdomen.threshold_end_n",
                            "threshold_end_n and grow_s go together")
        end = self.number(a, "threshold_end_n", "abdomen.threshold_end_n") if "threshold_end_n" in a else None
        grow = self.number(a, "grow_s", "abdomen.grow_s") if "grow_s" in a else 0.0
        return WholeAbdomen(self.number(a, "threshold_n", "abdomen.threshold_n"),
                            self.number(a, "gain", "abdomen.gain"), tender, end, grow,
                            self.response(a["cough"], "abdomen.cough") if "cough" in a else None,
                            self.response(a["percussion"], "abdomen.percussion") if "percussion" in a else None)

    def case(self, data: dict[str, Any]) -> Case:
        d = self.table(data, "", _TOP_KEYS, {"name", "title", "summary"})
        if "schema" in d and d["schema"] != SCHEMA:
            raise self.fail("schema", f"{d['schema']!r} is not supported; expected {SCHEMA!r}")
        name = self.text(d, "name", "name")
        if not NAME_PATTERN.fullmatch(name):
            raise self.fail("name", f"{name!r}: use lower-case letters, digits, _ and -")
        sites_data = d.get("site", [])
        if not isinstance(sites_data, list):
            raise self.fail("site", "expected an array of tables ([[site]])")
        sites = tuple(Site(**self.site_like(s, f"site[{i}]", False)) for i, s in enumerate(sites_data))
        names = [s.name for s in sites]
        if len(set(names)) != len(names):
            raise self.fail("site", f"site names must differ: {names}")
        referred_data = d.get("referred", [])
        if not isinstance(referred_data, list):
            raise self.fail("referred", "expected an array of tables ([[referred]])")
        referred = []
        for i, r in enumerate(referred_data):
            fields = self.site_like(r, f"referred[{i}]", True)
            felt = r["felt_at"]
            if felt not in names:
                raise self.fail(f"referred[{i}].felt_at", f"{felt!r} is not a site of this case; sites: "
                                                          f"{', '.join(names) or '(none)'}")
            referred.append(Referred(**fields, felt_at=felt))
        rebound = None
        if "rebound" in d:
            r = self.table(d["rebound"], "rebound", _REBOUND_KEYS, _REBOUND_KEYS - {"site", "everywhere"} - _CITE)
            everywhere = r.get("everywhere", False)
            if not isinstance(everywhere, bool):
                raise self.fail("rebound.everywhere", f"expected true or false, got {everywhere!r}")
            site = r.get("site")
            if (site is None) == (not everywhere):
                raise self.fail("rebound.site", "give either site = NAME or everywhere = true")
            if site is not None and site not in names:
                raise self.fail("rebound.site", f"{site!r} is not a site of this case; sites: "
                                                f"{', '.join(names) or '(none)'}")
            f, rate, near, memory, pain, decay = (self.number(r, k, f"rebound.{k}") for k in (
                "min_force_n", "rate_n_per_s", "near_spreads", "memory_s", "pain", "decay_s"))
            rebound = Rebound(site, f, rate, near, memory, pain, decay, *self.cite(r, "rebound"))
        abdomen = self.abdomen(d["abdomen"]) if "abdomen" in d else None
        if not sites and abdomen is None:
            raise self.fail("site", "a case needs at least one [[site]] or an [abdomen] table")
        rest = None
        if "rest" in d:
            t = self.table(d["rest"], "rest", _REST_KEYS, {"pain", "region"})
            rest = RestPain(self.number(t, "pain", "rest.pain"), self.region(t, "rest.region"), *self.cite(t, "rest"))
        judgement = d.get("judgement", [])
        if isinstance(judgement, str):
            judgement = [judgement]
        if not isinstance(judgement, list) or not all(isinstance(j, str) and j.strip() for j in judgement):
            raise self.fail("judgement", f"expected a list of non-empty strings, got {judgement!r}")
        return Case(name, self.text(d, "title", "title"), self.text(d, "summary", "summary"), sites, rebound,
                    tuple(referred), abdomen, str(self.path),
                    self.text(d, "source", "source") if "source" in d else "", tuple(judgement),
                    self.history(d["history"]) if "history" in d else None, rest)


def scale_forces(case: Case, scale: float) -> Case:
    """The case on a phantom `scale` times as stiff: every force (and force rate) times `scale`,
    every pain per newton divided by it, so the pain for a given depth stays the same."""
    if scale == 1.0:
        return case
    r = dataclasses.replace

    def site_like(t):
        return r(t, onset_n=t.onset_n * scale, gain=t.gain / scale)

    sites = tuple(r(site_like(s),
                    inspiration=s.inspiration and r(s.inspiration, min_force_n=s.inspiration.min_force_n * scale,
                                                    gain=s.inspiration.gain / scale),
                    guarding=s.guarding and r(s.guarding, onset_n=s.guarding.onset_n * scale)) for s in case.sites)
    rebound = case.rebound and r(case.rebound, min_force_n=case.rebound.min_force_n * scale,
                                 rate_n_per_s=case.rebound.rate_n_per_s * scale)
    ab = case.abdomen
    abdomen = ab and r(ab, threshold_n=ab.threshold_n * scale, gain=ab.gain / scale,
                       threshold_end_n=None if ab.threshold_end_n is None else ab.threshold_end_n * scale)
    return r(case, sites=sites, rebound=rebound, referred=tuple(site_like(t) for t in case.referred), abdomen=abdomen)


def parse_case(text: str, path: str | Path = "<case>") -> Case:
    reader = _Reader(Path(path))
    try:
        data = files.loads_toml(text, path)
    except InputError as exc:
        raise reader.fail("", exc.detail()) from exc
    return reader.case(data)


def load_case(path: str | Path) -> Case:
    path = Path(path)
    try:  # a regular file of at most files.LIMITS["case"] bytes (not /dev/zero, not a FIFO)
        text = files.read_text(path, "case")
    except InputError as exc:
        raise CaseError(path, "", f"cannot read the case file: {exc.detail()}") from exc
    return parse_case(text, path)


def cases_dir() -> Path:
    """Shipped cases: package data, so a wheel and the bundle have them."""
    return Path(__file__).resolve().parents[1] / "data" / "cases"


def shipped_cases() -> dict[str, Case]:
    cases = [load_case(p) for p in sorted(cases_dir().glob("*.toml"))]
    return {c.name: c for c in cases}


def resolve_case(name_or_path: str, rng: random.Random | None = None) -> Case:
    """A shipped case by name, `surprise` (a shipped case drawn at random; `random` is its old name), or a
    case file."""
    cases = shipped_cases()
    if name_or_path in cases:
        return cases[name_or_path]
    if name_or_path in ("surprise", "random"):
        return cases[(rng or random.Random()).choice(sorted(cases))]
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return load_case(path)
    raise CaseError(path, "", f"no such case; shipped cases: {', '.join(sorted(cases))}, surprise, or a .toml file")
