"""The pain model: pain 0..100 per frame from filtered force, centre of pressure and dF/dt.

Pure and vectorised over blocks like the signal pipeline; the only state carried across blocks
is the rebound's (when the last deep press near its site was, when it last fired).

With F the filtered force (N), (x, y) the centre of pressure in body mm (see abdomen.py) and t
the frame time (s):

- a tender site k (centre c, spreads s, onset F0, gain g) and likewise a referred term:
      w_k = exp(-((x - cx)/sx)^2 / 2 - ((y - cy)/sy)^2 / 2)        (0 where there is no position)
      p_k = g * w_k * max(0, F - F0)
  a site's pain is felt in its region; a referred term's at the site it names (Rovsing's sign);
- the whole-abdomen term: p_a = g_a * max(0, F - F_a), felt where the hand is;
- rebound: armed by a frame with F >= min_force near the site (w >= exp(-near^2 / 2); anywhere
  on the phantom for `everywhere`) that is not itself a fast release; it fires at the first
  frame with dF/dt < -rate within memory_s of the last armed frame (and memory_s after the
  previous rebound), then adds  p_r = pain * exp(-(t - t_fire) / decay_s)  from that frame on;
- voluntary guarding at a site: p_g = pain * w * clip((F - onset) / GUARD_RAMP_N, 0, 1);
- inspiration (`inspire(t0)`, Murphy's sign): the breath a(t) = clip((t - t0) / breath_s, 0, 1)
  until breath_s + BREATH_HOLD_S; p_i = a * g * w * max(0, F - min_force). When p_i reaches the
  site's catch_pain the breath stops (the catch): a then fades with CATCH_FADE_S;
- cough (`cough(tc)`): p_c = pain * exp(-(t - tc) / decay_s), felt at the site, no press needed;
- percussion: a tap (the force above touch_min_n for at most tap_max_s, peaking at most
  tap_max_n) ending at te with the hand at distance weight w gives pain * w * exp(-(t - te) / decay_s)
  (of several taps, or coughs, the largest counts: a new one renews the pain, it does not pile up);
- rest pain: a constant, felt where the case says;
- pain = min(100, sum of the terms). The term that gives most says where the pain is felt and
  why (`term`, named by `PainModel.term_names` and `term_causes`: "tenderness" for a site or a
  tender abdomen, "referred" for a referred term, "excess_force" for the whole-abdomen term of a
  non-tender abdomen - pain caused only by pressing too hard - "rebound", and the sign of a
  sign's term: "guarding", "murphy", "cough", "percussion"; "rest" for rest pain).

Each test of a sign gives a record (`PainFrames.signs`): the frame, the sign, the site it was
tested at (None: the manoeuvre was done elsewhere), whether the patient showed it, a caption.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robopatient.teaching.abdomen import AbdomenMap, region_index
from robopatient.teaching.cases import Case, Referred, Response, Site

UNDER_HAND = -2  # a term felt where the hand is (whole abdomen, rebound everywhere)
GUARD_RAMP_N = 2.0  # guarding is full 2 N above its onset: the wall tenses at once (judgement call)
BREATH_HOLD_S = 0.5  # a full breath is held this long before it counts as painless (judgement call)
CATCH_FADE_S = 0.3  # after the catch the breath is let out quickly (judgement call)


@dataclass(frozen=True)
class SignParams:
    """What the model needs of the teaching settings (defaults: TeachingConfig's)."""

    touch_min_n: float = 3.0
    light_max_n: float = 15.0
    positive_pain: float = 20.0  # a sign is shown when its pain reaches this (the mild level)
    near_spreads: float = 1.5  # "at the site": within this many spreads of its centre
    breath_s: float = 2.0
    tap_max_n: float = 12.0
    tap_max_s: float = 0.25

    @classmethod
    def from_config(cls, c: Any) -> "SignParams":
        return cls(c.touch_min_n, c.light_max_n, float(c.levels[0]), c.sign_near_spreads, c.breath_s,
                   c.tap_max_n, c.tap_max_s)


@dataclass
class PainFrames:
    pain: np.ndarray  # (n,) 0..100
    felt: np.ndarray  # (n,) index into REGIONS of where the pain is felt; -1 when there is none
    region: np.ndarray  # (n,) index into REGIONS under the hand; -1 off the phantom / no position
    body_mm: np.ndarray  # (n, 2) centre of pressure in body mm (NaN without a position)
    rebounds: np.ndarray  # indices of the frames where a rebound fired
    term: np.ndarray  # (n,) index of the term that gives most pain (PainModel.term_names); -1 when none
    signs: list[dict[str, Any]] = field(default_factory=list)  # {i, sign, site, positive, caption}
    catches: list[int] = field(default_factory=list)  # frames of an inspiratory catch (Murphy's sign)


def proximity(body_xy: np.ndarray, centres: np.ndarray, spreads: np.ndarray) -> np.ndarray:
    """(n, K) Gaussian weights of n positions to K centres; 0 for NaN positions."""
    d = (body_xy[:, None, :] - centres[None, :, :]) / spreads[None, :, :]
    w = np.exp(-0.5 * (d * d).sum(axis=2))
    return np.where(w == w, w, 0.0)  # NaN -> 0 (np.nan_to_num costs 10x more on a live frame)


def term_pain(force: np.ndarray, weights: np.ndarray, onsets: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """(n, K) pain of K site-like terms: gain * weight * max(0, F - onset)."""
    return gains[None, :] * weights * np.maximum(force[:, None] - onsets[None, :], 0.0)


def decaying(t: np.ndarray, starts: list[tuple[float, float]], decay_s: float) -> np.ndarray:
    """The largest over (t0, amplitude) of amplitude * exp(-(t - t0) / decay_s) from t0 on: a
    second tap or cough renews the pain, it does not pile up."""
    out = np.zeros(len(t))
    for t0, amp in starts:
        dt = t - t0
        out = np.maximum(out, np.where(dt >= 0, amp * np.exp(-np.maximum(dt, 0.0) / decay_s), 0.0))
    return out


class PainModel:
    def __init__(self, case: Case, amap: AbdomenMap | None = None, params: SignParams | None = None):
        self.case = case
        self.map = amap or AbdomenMap()
        self.params = params or SignParams()
        terms: list[Site | Referred] = [*case.sites, *case.referred]
        self._centres = np.asarray([self.centre_of(t) for t in terms], dtype=float).reshape(-1, 2)
        self._spreads = np.asarray([t.spread_mm for t in terms], dtype=float).reshape(-1, 2)
        self._onsets = np.asarray([t.onset_n for t in terms], dtype=float)
        self._gains = np.asarray([t.gain for t in terms], dtype=float)
        felt = [region_index(s.region) for s in case.sites]
        felt += [region_index(case.site(r.felt_at).region) for r in case.referred]
        self._felt = np.asarray(felt, dtype=np.int64)
        self._near_w = float(np.exp(-0.5 * self.params.near_spreads ** 2))
        self.rest_pain = case.rest.pain if case.rest is not None else 0.0  # felt whatever the hand does
        names = [t.name for t in terms]
        causes = ["tenderness"] * len(case.sites) + ["referred"] * len(case.referred)
        if case.abdomen is not None:
            names.append("abdomen")
            causes.append("tenderness" if case.abdomen.tender else "excess_force")
        if case.rebound is not None:
            names.append("rebound")
            causes.append("rebound")
        for sign, has in (("guarding", lambda s: s.guarding), ("murphy", lambda s: s.inspiration),
                          ("cough", lambda s: s.cough)):
            for site in case.sites:
                if has(site):
                    names.append(f"{sign}:{site.name}")
                    causes.append(sign)
            if sign == "cough" and case.abdomen is not None and case.abdomen.cough is not None:
                names.append("cough:abdomen")
                causes.append("cough")
        for site in case.sites:
            if site.percussion is not None:
                names.append(f"percussion:{site.name}")
                causes.append("percussion")
        if case.abdomen is not None and case.abdomen.percussion is not None:
            names.append("percussion:abdomen")
            causes.append("percussion")
        if case.rest is not None:
            names.append("rest")
            causes.append("rest")
        self.term_names: tuple[str, ...] = tuple(names)  # in the order of the columns of `process`
        self.term_causes: tuple[str, ...] = tuple(causes)
        rb = case.rebound
        self._rebound_site = None
        if rb is not None and rb.site is not None:
            i = [s.name for s in case.sites].index(rb.site)
            self._rebound_site = (self._centres[i:i + 1], self._spreads[i:i + 1], int(self._felt[i]))
        self.reset()

    def centre_of(self, t: Site | Referred) -> tuple[float, float]:
        """Body mm of a site: its centre, its landmark, or its region's centre."""
        if t.centre_mm is not None:
            return t.centre_mm
        landmark = getattr(t, "landmark", None)
        return self.map.landmark_body_mm(landmark) if landmark else self.map.region_centre_body_mm(t.region)

    def reset(self) -> None:
        self._last_arm = -np.inf
        self._last_fire = -np.inf
        self._breath: dict[str, Any] | None = None  # t0, catch_t, catch_a, site
        self._coughs: list[float] = []
        self._new_coughs: list[float] = []
        self._taps: list[tuple[float, np.ndarray]] = []  # (end time, body mm) of the taps so far
        self._touching = False
        self._press_no = 0
        self._segment: dict[str, Any] | None = None  # the touch in progress: start, peak, position
        self._recorded: set[tuple] = set()

    # ------------------------------------------------------------ manoeuvres (exam time)

    def inspire(self, t0: float) -> None:
        """The patient breathes in from exam time t0 (a new breath replaces one in progress)."""
        self._breath = {"t0": float(t0), "catch_t": None, "catch_a": 0.0, "site": None, "decided": False}

    def cough(self, t0: float) -> None:
        self._new_coughs.append(float(t0))

    # ------------------------------------------------------------ frames

    def process(self, t: np.ndarray, force: np.ndarray, cop_mm: np.ndarray, dfdt: np.ndarray) -> PainFrames:
        t = np.asarray(t, dtype=float)
        force = np.asarray(force, dtype=float)
        cop = np.asarray(cop_mm, dtype=float).reshape(-1, 2)
        n = len(t)
        body = self.map.body_mm(cop)
        region = self.map.regions_of_body_mm(body)
        records: list[dict[str, Any]] = []
        weights = proximity(body, self._centres, self._spreads)
        press_no = self._presses(force)
        cols = [term_pain(force, weights, self._onsets, self._gains)]
        felt_of = [self._felt]  # per term: the region it is felt in; UNDER_HAND: where the hand is
        ab = self.case.abdomen
        if ab is not None:
            cols.append((ab.gain * np.maximum(force - ab.threshold_at(t), 0.0))[:, None])
            felt_of.append(np.array([UNDER_HAND]))
        fired = np.empty(0, dtype=np.int64)
        if self.case.rebound is not None:
            rebound_pain, fired = self._rebound(t, force, body, region, np.asarray(dfdt, dtype=float))
            cols.append(rebound_pain[:, None])
            felt_of.append(np.array([UNDER_HAND if self._rebound_site is None else self._rebound_site[2]]))
            for i in fired.tolist():
                records.append(self._record(i, "rebound", self.case.rebound.site or "abdomen", True,
                                            "The patient cries out as the hand lets go"))
        extra, catches = self._signs(t, force, body, region, weights, press_no, records)
        for pain_col, felt_col in extra:
            cols.append(pain_col[:, None])
            felt_of.append(np.array([felt_col]))
        if self.case.rest is not None:
            cols.append(np.full((n, 1), self.case.rest.pain))
            felt_of.append(np.array([region_index(self.case.rest.region)]))
        terms = np.concatenate(cols, axis=1)
        if terms.shape[1] == 0:
            none = np.full(n, -1, dtype=np.int64)
            return PainFrames(np.zeros(n), none, region, body, fired, none, records, catches)
        pain = np.minimum(terms.sum(axis=1), 100.0)
        top = terms.argmax(axis=1)
        felt = np.concatenate(felt_of)[top]
        felt = np.where(felt == UNDER_HAND, region, felt)
        records.sort(key=lambda r: r["i"])
        hurts = pain > 0
        return PainFrames(pain, np.where(hurts, felt, -1).astype(np.int64), region, body, fired,
                          np.where(hurts, top, -1).astype(np.int64), records, catches)

    def _record(self, i: Any, sign: str, site: str | None, positive: bool, caption: str = "") -> dict[str, Any]:
        return {"i": int(i), "sign": sign, "site": site, "positive": bool(positive), "caption": caption}

    def _once(self, key: tuple) -> bool:
        """True the first time `key` is seen (one record per sign, site and press)."""
        if key in self._recorded:
            return False
        self._recorded.add(key)
        return True

    def _presses(self, force: np.ndarray) -> np.ndarray:
        """Per frame: the number of the touch (force >= touch_min_n) it belongs to (0: none yet);
        and the taps among the touches that ended, appended to self._taps."""
        touching = force >= self.params.touch_min_n
        prev = np.concatenate([[self._touching], touching[:-1]])
        starts = touching & ~prev
        press_no = self._press_no + np.cumsum(starts)
        self._press_no = int(press_no[-1]) if len(press_no) else self._press_no
        self._touching = bool(touching[-1]) if len(touching) else self._touching
        return press_no

    def _tap_ends(self, t, force, body) -> list[tuple[int, np.ndarray]]:
        """Frames where a tap ended (force back below touch_min_n after a short, light touch), and
        where the hand was at its peak. A per-frame loop over the touch edges only."""
        p = self.params
        touching = force >= p.touch_min_n
        prev = np.concatenate([[self._segment is not None], touching[:-1]])
        edges = np.flatnonzero(touching != prev)
        out = []
        pos = 0
        for e in [*edges.tolist(), len(t)]:
            seg = self._segment
            if seg is not None and e > pos:  # frames pos..e-1 belong to the touch in progress
                k = pos + int(np.argmax(force[pos:e]))
                if force[k] > seg["peak"]:
                    seg["peak"], seg["body"] = float(force[k]), body[k]
            if e == len(t):
                break
            if touching[e]:
                self._segment = {"start": float(t[e]), "peak": float(force[e]), "body": body[e]}
            elif seg is not None:
                if seg["peak"] <= p.tap_max_n and t[e] - seg["start"] <= p.tap_max_s:
                    out.append((e, seg["body"]))
                self._segment = None
            pos = e
        return out

    def _signs(self, t, force, body, region, weights, press_no, records):
        """The sign terms: (pain column, felt region) each, and the frames of a catch."""
        p = self.params
        n = len(t)
        cols: list[tuple[np.ndarray, int]] = []
        sites = self.case.sites
        near = weights[:, :len(sites)] >= self._near_w  # (n, sites)
        touching = force >= p.touch_min_n
        # voluntary guarding: a light touch near the site
        for k, s in enumerate(sites):
            g = s.guarding
            if g is None:
                continue
            col = g.pain * weights[:, k] * np.clip((force - g.onset_n) / GUARD_RAMP_N, 0.0, 1.0)
            cols.append((col, int(self._felt[k])))
            for i in np.flatnonzero(near[:, k] & touching):
                if self._once(("guarding", s.name, int(press_no[i]), "tested")):
                    records.append(self._record(i, "guarding", s.name, False))
            for i in np.flatnonzero(col >= p.positive_pain):
                if self._once(("guarding", s.name, int(press_no[i]), "positive")):
                    records.append(self._record(i, "guarding", s.name, True, "The patient tenses the abdominal wall"))
        # Rovsing's sign: pressing the referred site, pain felt at the other
        for j, r in enumerate(self.case.referred):
            k = len(sites) + j
            w = weights[:, k]
            col = r.gain * w * np.maximum(force - r.onset_n, 0.0)
            for i in np.flatnonzero((w >= self._near_w) & (force >= r.onset_n)):
                if self._once(("rovsing", r.name, int(press_no[i]), "tested")):
                    records.append(self._record(i, "rovsing", r.name, False))
            for i in np.flatnonzero(col >= p.positive_pain):
                if self._once(("rovsing", r.name, int(press_no[i]), "positive")):
                    records.append(self._record(i, "rovsing", r.name, True))
        catches = self._inspiration(t, force, weights, near, touching, cols, records)
        # cough: a pain at the cough sites (or all over), no press needed
        for tc in self._new_coughs:
            at = [s for s in sites if s.cough is not None]
            positive = bool(at) or bool(self.case.abdomen and self.case.abdomen.cough)
            where = at[0].name if at else ("abdomen" if positive else None)
            records.append(self._record(min(int(np.searchsorted(t, tc)), n - 1), "cough", where, positive,
                                        "The patient coughs and winces" if positive else "The patient coughs: no pain"))
        self._coughs += self._new_coughs
        self._new_coughs = []
        for k, s in enumerate(sites):
            if s.cough is not None:
                cols.append((decaying(t, [(tc, s.cough.pain) for tc in self._coughs], s.cough.decay_s),
                             int(self._felt[k])))
        ab = self.case.abdomen
        if ab is not None and ab.cough is not None:
            cols.append((decaying(t, [(tc, ab.cough.pain) for tc in self._coughs], ab.cough.decay_s),
                         region_index("umbilical")))
        # percussion: light quick taps
        for end, at_body in self._tap_ends(t, force, body):
            self._taps.append((float(t[end]), at_body))
            best: tuple[float, str | None] = (0.0, None)
            for k, s in enumerate(sites):
                if s.percussion is not None:
                    w = float(proximity(at_body[None, :], self._centres[k:k + 1], self._spreads[k:k + 1])[0, 0])
                    if w >= self._near_w and s.percussion.pain * w > best[0]:
                        best = (s.percussion.pain * w, s.name)
            whole = ab.percussion if ab is not None else None
            if whole is not None and np.isfinite(at_body).all() and whole.pain > best[0]:
                best = (whole.pain, "abdomen")
            positive = best[0] >= p.positive_pain
            records.append(self._record(end, "percussion", best[1], positive, "The tap hurts" if positive else ""))
        taps_recent = [(te, b) for te, b in self._taps if te >= float(t[0]) - 30.0] if n else []
        self._taps = taps_recent
        for k, s in enumerate(sites):
            resp: Response | None = s.percussion
            if resp is not None:
                ws = [float(proximity(b[None, :], self._centres[k:k + 1], self._spreads[k:k + 1])[0, 0])
                      for _, b in taps_recent]  # a tap hurts only over the site (where it is tested)
                amps = [(te, resp.pain * w) for (te, _), w in zip(taps_recent, ws) if w >= self._near_w]
                cols.append((decaying(t, amps, resp.decay_s), int(self._felt[k])))
        if ab is not None and ab.percussion is not None:
            amps = [(te, ab.percussion.pain) for te, b in taps_recent if np.isfinite(b).all()]
            cols.append((decaying(t, amps, ab.percussion.decay_s), UNDER_HAND))
        return cols, catches

    def _inspiration(self, t, force, weights, near, touching, cols, records) -> list[int]:
        """Murphy's sign: the breath, its pain at each inspiration site, the catch."""
        b = self._breath
        n = len(t)
        if b is None or not n:  # no breath: the columns stay (term_names), at zero
            cols += [(np.zeros(n), int(self._felt[k])) for k, s in enumerate(self.case.sites) if s.inspiration]
            return []
        t0 = b["t0"]
        end = t0 + self.params.breath_s + BREATH_HOLD_S
        if b["catch_t"] is None:
            a = np.where((t >= t0) & (t <= end), np.clip((t - t0) / self.params.breath_s, 0.0, 1.0), 0.0)
        else:
            a = b["catch_a"] * np.exp(-np.maximum(t - b["catch_t"], 0.0) / CATCH_FADE_S) * (t >= b["catch_t"])
        sites = [(k, s.name, s.inspiration) for k, s in enumerate(self.case.sites) if s.inspiration is not None]
        for k, name, _ in sites:
            if b["site"] is None and ((a > 0) & near[:, k] & touching).any():
                b["site"] = name

        def pains(breath):
            return [breath * ins.gain * weights[:, k] * np.maximum(force - ins.min_force_n, 0.0) for k, _, ins in sites]
        cols_now = pains(a)
        catches: list[int] = []
        if b["catch_t"] is None:
            for (k, name, ins), col in zip(sites, cols_now):
                hit = np.flatnonzero(col >= ins.catch_pain)
                if len(hit):
                    i = int(hit[0])
                    b.update(catch_t=float(t[i]), catch_a=float(a[i]), site=name, decided=True)
                    cols_now = pains(np.where(t > t[i], a[i] * np.exp(-(t - t[i]) / CATCH_FADE_S), a))
                    catches.append(i)
                    records.append(self._record(i, "murphy", name, True, "The patient catches their breath in pain"))
                    break
        cols += [(col, int(self._felt[k])) for (k, _, _), col in zip(sites, cols_now)]
        if not b["decided"] and t[-1] > end:
            b["decided"] = True
            i = min(int(np.searchsorted(t, end)), n - 1)
            records.append(self._record(i, "murphy", b["site"], False, "The patient takes a full breath in"))
        if b["decided"] and t[-1] > max(end, (b["catch_t"] or 0.0) + 10 * CATCH_FADE_S):
            self._breath = None  # over: the pain of the catch has faded
        return catches

    def _rebound(self, t, force, body, region, dfdt):
        rb = self.case.rebound
        if rb is None:  # called only for a case with rebound tenderness
            raise ValueError(f"case {self.case.name!r} has no rebound tenderness")
        if self._rebound_site is None:
            near = region >= 0
        else:
            centre, spread, _ = self._rebound_site
            near = proximity(body, centre, spread)[:, 0] >= np.exp(-0.5 * rb.near_spreads ** 2)
        arm = (force >= rb.min_force_n) & near & (dfdt >= -rb.rate_n_per_s)
        releases = np.flatnonzero(dfdt < -rb.rate_n_per_s)
        fired: list[int] = []
        if not len(releases):  # the usual block: only the arming time moves on
            if arm.any():
                self._last_arm = max(self._last_arm, float(t[arm][-1]))
            since = t - self._last_fire  # inf before the first rebound
        else:
            arm_t = np.maximum.accumulate(np.concatenate([[self._last_arm], np.where(arm, t, -np.inf)]))[1:]
            previous_fire = self._last_fire
            # Fast releases are rare (a few frames per exam): a loop over them only.
            for i in releases:
                if (arm_t[i] > self._last_fire and t[i] - arm_t[i] <= rb.memory_s
                        and t[i] - self._last_fire > rb.memory_s):
                    self._last_fire = float(t[i])
                    fired.append(int(i))
            self._last_arm = float(arm_t[-1])
            fire_t = np.full(len(t), -np.inf)
            fire_t[fired] = t[fired]
            fire_t = np.maximum.accumulate(np.concatenate([[previous_fire], fire_t]))[1:]
            since = t - fire_t
        pain = rb.pain * np.exp(-since / rb.decay_s)  # exp(-inf) = 0: no rebound yet
        return pain, np.asarray(fired, dtype=np.int64)
