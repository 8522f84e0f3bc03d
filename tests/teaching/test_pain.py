"""The pain model on hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robopatient.teaching.abdomen import AbdomenMap
from robopatient.teaching.cases import Case, Rebound, Referred, Site, WholeAbdomen
from robopatient.teaching.pain import PainModel

AMAP = AbdomenMap()  # head at +y, the patient's right at -x
SITE = Site("s", "right_iliac", (-60.0, 50.0), (20.0, 10.0), onset_n=4.0, gain=2.0)


def plate(bx: float, by: float) -> tuple[float, float]:
    return AMAP.body_mm_to_plate(bx, by)


def run(model, force, pos, t=None, dfdt=None):
    force = np.atleast_1d(np.asarray(force, dtype=float))
    n = len(force)
    t = np.arange(n) * 0.0125 if t is None else np.asarray(t, dtype=float)
    cop = np.tile(pos, (n, 1)) if np.ndim(pos) == 1 else np.asarray(pos, dtype=float)
    return model.process(t, force, cop, np.zeros(n) if dfdt is None else np.asarray(dfdt, dtype=float))


def test_body_mm_of_the_default_map():
    # +x toward the patient's left (plate +x), +y toward the feet (plate -y)
    assert plate(-60, 50) == (-60.0, -50.0)


def test_site_centre_vs_two_spreads_away_and_onset():
    m = PainModel(Case("c", "C", "s", sites=(SITE,)), AMAP)
    at_centre = run(m, [3.0, 4.0, 10.0], plate(-60, 50))
    assert at_centre.pain.tolist() == pytest.approx([0.0, 0.0, 2.0 * 6.0])  # below / at / above onset
    two_x = run(m, [10.0], plate(-60 + 40, 50)).pain[0]  # 2 spreads across (20 mm each)
    assert two_x == pytest.approx(12.0 * math.exp(-2.0))
    two_y = run(m, [10.0], plate(-60, 50 + 20)).pain[0]  # 2 spreads along (10 mm each)
    assert two_y == pytest.approx(12.0 * math.exp(-2.0))
    both = run(m, [10.0], plate(-60 + 20, 50 - 10)).pain[0]  # one spread on each axis
    assert both == pytest.approx(12.0 * math.exp(-1.0))
    assert at_centre.felt[-1] == 6  # right iliac


def test_no_position_means_no_site_pain_but_whole_abdomen_term_applies():
    case = Case("c", "C", "s", sites=(SITE,), abdomen=WholeAbdomen(30.0, 1.5, False))
    m = PainModel(case, AMAP)
    r = run(m, [35.0], [np.nan, np.nan])
    assert r.pain[0] == pytest.approx(1.5 * 5.0)
    assert r.felt[0] == -1 and r.region[0] == -1  # hurts, but nowhere on the map
    r2 = run(m, [35.0], plate(60, -60))  # far from the site: only the whole-abdomen term
    assert r2.pain[0] == pytest.approx(7.5, rel=1e-3)
    assert r2.felt[0] == r2.region[0] == 2  # felt where the hand is: left hypochondrium


def test_pain_is_capped_at_100():
    m = PainModel(Case("c", "C", "s", sites=(SITE,)), AMAP)
    assert run(m, [200.0], plate(-60, 50)).pain[0] == 100.0


def test_referred_pain_is_felt_at_its_site():
    rovsing = Referred("r", "left_iliac", (60.0, 50.0), (20.0, 20.0), onset_n=10.0, gain=1.0, felt_at="s")
    m = PainModel(Case("c", "C", "s", sites=(SITE,), referred=(rovsing,)), AMAP)
    r = run(m, [25.0], plate(60, 50))
    site_part = 2.0 * 21.0 * math.exp(-0.5 * (120 / 20) ** 2)
    assert r.pain[0] == pytest.approx(15.0 + site_part)
    assert r.region[0] == 8 and r.felt[0] == 6  # pressed on the left, felt on the right


REBOUND = Rebound("s", min_force_n=15.0, rate_n_per_s=100.0, near_spreads=1.5, memory_s=1.0, pain=90.0,
                  decay_s=0.5)


def press_then_release(release_s: float, dt: float = 0.0125):
    t = np.arange(0.0, 3.0, dt)
    f = np.interp(t, [0, 0.5, 1.5, 1.5 + release_s, 3.0], [1, 25, 25, 1, 1])
    return t, f, np.gradient(f, t)


@pytest.mark.parametrize("release_s,fires", [(0.1, True), (1.0, False)])
def test_rebound_on_fast_release_not_on_slow(release_s, fires):
    m = PainModel(Case("c", "C", "s", sites=(SITE,), rebound=REBOUND), AMAP)
    t, f, d = press_then_release(release_s)
    r = run(m, f, plate(-60, 50), t=t, dfdt=d)
    assert (len(r.rebounds) == 1) is fires
    if fires:
        i = int(r.rebounds[0])
        assert t[i] >= 1.5 and d[i] < -100.0
        later = i + 20  # 0.25 s later: 90 * exp(-0.25 / 0.5) on top of the (released) press
        assert r.pain[later] >= 90.0 * math.exp(-(t[later] - t[i]) / 0.5) - 1e-9
        assert r.felt[i] == 6


def test_rebound_needs_the_deep_press_near_the_site_and_recent():
    m = PainModel(Case("c", "C", "s", sites=(SITE,), rebound=REBOUND), AMAP)
    t, f, d = press_then_release(0.1)
    assert len(run(m, f, plate(60, -60), t=t, dfdt=d).rebounds) == 0  # far from the site
    shallow = np.minimum(f, 12.0)
    m.reset()
    assert len(run(m, shallow, plate(-60, 50), t=t, dfdt=np.gradient(shallow, t) * 10).rebounds) == 0


def test_rebound_state_carries_across_blocks():
    m = PainModel(Case("c", "C", "s", sites=(SITE,), rebound=REBOUND), AMAP)
    t, f, d = press_then_release(0.1)
    pos = np.tile(plate(-60, 50), (len(t), 1))
    fired = []
    for i in range(0, len(t), 3):  # blocks of 3 frames, as an 80 Hz board delivers them
        sl = slice(i, i + 3)
        fired += (m.process(t[sl], f[sl], pos[sl], d[sl]).rebounds + i).tolist()
    whole = PainModel(Case("c", "C", "s", sites=(SITE,), rebound=REBOUND), AMAP)
    assert fired == whole.process(t, f, pos, d).rebounds.tolist() and len(fired) == 1
