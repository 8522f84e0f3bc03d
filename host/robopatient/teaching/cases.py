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

`load_case` refuses anything else with a `CaseError` naming the file, the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import random
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robopatient import files
from robopatient.errors import InputError, RobopatientError
from robopatient.teaching.abdomen import REGIONS

SCHEMA = "robopatient.case/1"
NAME_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_-]*$")


class CaseError(RobopatientError):
    """A case file that cannot be used; the message names the file, the key and what is allowed."""

    def __init__(self, path: str | Path, key: str, message: str):
        self.path, self.key = Path(path), key
        super().__init__(f"{path}: {key}: {message}" if key else f"{path}: {message}")


@dataclass(frozen=True)
class Site:
    name: str
    region: str
    centre_mm: tuple[float, float] | None  # body mm; None: the region's centre
    spread_mm: tuple[float, float]
    onset_n: float
    gain: float


@dataclass(frozen=True)
class Rebound:
    site: str | None  # None: everywhere
    min_force_n: float
    rate_n_per_s: float
    near_spreads: float
    memory_s: float
    pain: float
    decay_s: float


@dataclass(frozen=True)
class Referred:
    name: str
    region: str
    centre_mm: tuple[float, float] | None
    spread_mm: tuple[float, float]
    onset_n: float
    gain: float
    felt_at: str  # a site name


@dataclass(frozen=True)
class WholeAbdomen:
    threshold_n: float
    gain: float
    tender: bool


@dataclass(frozen=True)
class Case:
    name: str
    title: str
    summary: str
    sites: tuple[Site, ...] = ()
    rebound: Rebound | None = None
    referred: tuple[Referred, ...] = ()
    abdomen: WholeAbdomen | None = None
    source: str = ""  # the file it came from

    @property
    def tender_regions(self) -> tuple[str, ...]:
        """Regions where the patient feels pain, in map order (all nine for a tender abdomen)."""
        if self.abdomen is not None and self.abdomen.tender:
            return REGIONS
        named = {s.region for s in self.sites}
        return tuple(r for r in REGIONS if r in named)

    def site(self, name: str) -> Site:
        return next(s for s in self.sites if s.name == name)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# ------------------------------------------------------------------------ validation

_NUMBER_RANGES = {  # key -> (min, max)
    "threshold_n": (0.0, 200.0), "gain": (0.0, 100.0), "onset_n": (0.0, 200.0), "min_force_n": (0.0, 200.0),
    "rate_n_per_s": (1.0, 10_000.0), "near_spreads": (0.1, 10.0), "memory_s": (0.05, 30.0),
    "pain": (0.0, 100.0), "decay_s": (0.01, 30.0),
}
_SITE_KEYS = {"name", "region", "centre_mm", "spread_mm", "onset_n", "gain"}
_REFERRED_KEYS = _SITE_KEYS | {"felt_at"}
_REBOUND_KEYS = {"site", "everywhere", "min_force_n", "rate_n_per_s", "near_spreads", "memory_s", "pain", "decay_s"}
_ABDOMEN_KEYS = {"threshold_n", "gain", "tender"}
_TOP_KEYS = {"schema", "name", "title", "summary", "abdomen", "site", "rebound", "referred"}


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

    def pair(self, data: dict, key: str, full: str, lo: float, hi: float) -> tuple[float, float] | None:
        if key not in data:
            return None
        value = data[key]
        ok = (isinstance(value, list) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and lo <= v <= hi for v in value))
        if not ok:
            raise self.fail(full, f"expected two numbers between {lo:g} and {hi:g} mm, got {value!r}")
        return float(value[0]), float(value[1])

    def region(self, data: dict, full: str) -> str:
        value = data["region"]
        if value not in REGIONS:
            raise self.fail(full, f"{value!r} is not a region; allowed: {', '.join(REGIONS)}")
        return value

    def site_like(self, data: Any, key: str, referred: bool) -> dict[str, Any]:
        keys = _REFERRED_KEYS if referred else _SITE_KEYS
        d = self.table(data, key, keys, keys - {"centre_mm"})
        name = self.text(d, "name", f"{key}.name")
        if not NAME_PATTERN.fullmatch(name):
            raise self.fail(f"{key}.name", f"{name!r}: use lower-case letters, digits, _ and -")
        spread = self.pair(d, "spread_mm", f"{key}.spread_mm", 1.0, 1000.0)
        return {"name": name, "region": self.region(d, f"{key}.region"),
                "centre_mm": self.pair(d, "centre_mm", f"{key}.centre_mm", -1000.0, 1000.0),
                "spread_mm": spread, "onset_n": self.number(d, "onset_n", f"{key}.onset_n"),
                "gain": self.number(d, "gain", f"{key}.gain")}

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
            r = self.table(d["rebound"], "rebound", _REBOUND_KEYS, _REBOUND_KEYS - {"site", "everywhere"})
            everywhere = r.get("everywhere", False)
            if not isinstance(everywhere, bool):
                raise self.fail("rebound.everywhere", f"expected true or false, got {everywhere!r}")
            site = r.get("site")
            if (site is None) == (not everywhere):
                raise self.fail("rebound.site", "give either site = NAME or everywhere = true")
            if site is not None and site not in names:
                raise self.fail("rebound.site", f"{site!r} is not a site of this case; sites: "
                                                f"{', '.join(names) or '(none)'}")
            rebound = Rebound(site, *(self.number(r, k, f"rebound.{k}") for k in
                                      ("min_force_n", "rate_n_per_s", "near_spreads", "memory_s", "pain", "decay_s")))
        abdomen = None
        if "abdomen" in d:
            a = self.table(d["abdomen"], "abdomen", _ABDOMEN_KEYS, {"threshold_n", "gain"})
            tender = a.get("tender", False)
            if not isinstance(tender, bool):
                raise self.fail("abdomen.tender", f"expected true or false, got {tender!r}")
            abdomen = WholeAbdomen(self.number(a, "threshold_n", "abdomen.threshold_n"),
                                   self.number(a, "gain", "abdomen.gain"), tender)
        if not sites and abdomen is None:
            raise self.fail("site", "a case needs at least one [[site]] or an [abdomen] table")
        return Case(name, self.text(d, "title", "title"), self.text(d, "summary", "summary"), sites, rebound,
                    tuple(referred), abdomen, str(self.path))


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
