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
- pain = min(100, sum of the terms). The term that gives most says where the pain is felt and
  why (`term`, named by `PainModel.term_names` and `term_causes`: "tenderness" for a site or a
  tender abdomen, "referred" for a referred term, "excess_force" for the whole-abdomen term of a
  non-tender abdomen - pain caused only by pressing too hard - and "rebound").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robopatient.teaching.abdomen import AbdomenMap, region_index
from robopatient.teaching.cases import Case, Referred, Site

UNDER_HAND = -2  # a term felt where the hand is (whole abdomen, rebound everywhere)


@dataclass
class PainFrames:
    pain: np.ndarray  # (n,) 0..100
    felt: np.ndarray  # (n,) index into REGIONS of where the pain is felt; -1 when there is none
    region: np.ndarray  # (n,) index into REGIONS under the hand; -1 off the phantom / no position
    body_mm: np.ndarray  # (n, 2) centre of pressure in body mm (NaN without a position)
    rebounds: np.ndarray  # indices of the frames where a rebound fired
    term: np.ndarray  # (n,) index of the term that gives most pain (PainModel.term_names); -1 when none


def proximity(body_xy: np.ndarray, centres: np.ndarray, spreads: np.ndarray) -> np.ndarray:
    """(n, K) Gaussian weights of n positions to K centres; 0 for NaN positions."""
    d = (body_xy[:, None, :] - centres[None, :, :]) / spreads[None, :, :]
    w = np.exp(-0.5 * (d * d).sum(axis=2))
    return np.where(w == w, w, 0.0)  # NaN -> 0 (np.nan_to_num costs 10x more on a live frame)


def term_pain(force: np.ndarray, weights: np.ndarray, onsets: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """(n, K) pain of K site-like terms: gain * weight * max(0, F - onset)."""
    return gains[None, :] * weights * np.maximum(force[:, None] - onsets[None, :], 0.0)


class PainModel:
    def __init__(self, case: Case, amap: AbdomenMap | None = None):
        self.case = case
        self.map = amap or AbdomenMap()
        terms: list[Site | Referred] = [*case.sites, *case.referred]
        centres = [t.centre_mm if t.centre_mm is not None else self.map.region_centre_body_mm(t.region)
                   for t in terms]
        self._centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        self._spreads = np.asarray([t.spread_mm for t in terms], dtype=float).reshape(-1, 2)
        self._onsets = np.asarray([t.onset_n for t in terms], dtype=float)
        self._gains = np.asarray([t.gain for t in terms], dtype=float)
        felt = [region_index(s.region) for s in case.sites]
        felt += [region_index(case.site(r.felt_at).region) for r in case.referred]
        self._felt = np.asarray(felt, dtype=np.int64)
        names = [t.name for t in terms]
        causes = ["tenderness"] * len(case.sites) + ["referred"] * len(case.referred)
        if case.abdomen is not None:
            names.append("abdomen")
            causes.append("tenderness" if case.abdomen.tender else "excess_force")
        if case.rebound is not None:
            names.append("rebound")
            causes.append("rebound")
        self.term_names: tuple[str, ...] = tuple(names)  # in the order of the columns of `process`
        self.term_causes: tuple[str, ...] = tuple(causes)
        rb = case.rebound
        self._rebound_site = None
        if rb is not None and rb.site is not None:
            i = [s.name for s in case.sites].index(rb.site)
            self._rebound_site = (self._centres[i:i + 1], self._spreads[i:i + 1], int(self._felt[i]))
        self.reset()

    def reset(self) -> None:
        self._last_arm = -np.inf
        self._last_fire = -np.inf

    def process(self, t: np.ndarray, force: np.ndarray, cop_mm: np.ndarray, dfdt: np.ndarray) -> PainFrames:
        t = np.asarray(t, dtype=float)
        force = np.asarray(force, dtype=float)
        cop = np.asarray(cop_mm, dtype=float).reshape(-1, 2)
        n = len(t)
        body = self.map.body_mm(cop)
        region = self.map.regions_of_body_mm(body)
        cols = [term_pain(force, proximity(body, self._centres, self._spreads), self._onsets, self._gains)]
        felt_of = [self._felt]  # per term: the region it is felt in; UNDER_HAND: where the hand is
        ab = self.case.abdomen
        if ab is not None:
            cols.append((ab.gain * np.maximum(force - ab.threshold_n, 0.0))[:, None])
            felt_of.append(np.array([UNDER_HAND]))
        fired = np.empty(0, dtype=np.int64)
        if self.case.rebound is not None:
            rebound_pain, fired = self._rebound(t, force, body, region, np.asarray(dfdt, dtype=float))
            cols.append(rebound_pain[:, None])
            felt_of.append(np.array([UNDER_HAND if self._rebound_site is None else self._rebound_site[2]]))
        terms = np.concatenate(cols, axis=1)
        if terms.shape[1] == 0:
            none = np.full(n, -1, dtype=np.int64)
            return PainFrames(np.zeros(n), none, region, body, fired, none)
        pain = np.minimum(terms.sum(axis=1), 100.0)
        top = terms.argmax(axis=1)
        felt = np.concatenate(felt_of)[top]
        felt = np.where(felt == UNDER_HAND, region, felt)
        hurts = pain > 0
        return PainFrames(pain, np.where(hurts, felt, -1).astype(np.int64), region, body, fired,
                          np.where(hurts, top, -1).astype(np.int64))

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
