"""The patient's signs: Murphy's (inspiration), cough and percussion tenderness, guarding, rest pain,
spreading; press files that test them; the ten shipped cases played by the systematic trainee."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import (
    SIGN_NAMES,
    Case,
    CaseError,
    Guarding,
    Inspiration,
    Response,
    RestPain,
    Site,
    WholeAbdomen,
    parse_case,
    scale_forces,
    shipped_cases,
)
from robopatient.teaching.create import new_exam
from robopatient.teaching.pain import PainModel, SignParams
from robopatient.teaching.scripted_trainee import TraineeError, load_trainee, make_trainee

AMAP = AbdomenMap()
DT = 0.0125  # 80 Hz


def frames(model, force, pos, t0: float = 0.0):
    force = np.asarray(force, dtype=float)
    t = t0 + np.arange(len(force)) * DT
    return model.process(t, force, np.tile(AMAP.body_mm_to_plate(*pos), (len(force), 1)), np.zeros(len(force)))


# ------------------------------------------------------------------ the model, on hand-computed values

MURPHY = Site("gb", "right_hypochondrium", None, (20.0, 20.0), onset_n=30.0, gain=1.0, landmark="right_costal_mcl",
              inspiration=Inspiration(min_force_n=5.0, gain=4.0, catch_pain=30.0))


def test_inspiration_raises_pain_only_while_breathing_in_and_catches():
    at = AMAP.landmark_body_mm("right_costal_mcl")
    m = PainModel(Case("c", "C", "s", sites=(MURPHY,)), AMAP, SignParams(breath_s=2.0))
    held = frames(m, np.full(80, 15.0), at)  # 1 s held, no breath: 15 N is below the site's onset
    assert held.pain.max() == 0.0 and not held.signs
    m.inspire(1.0)
    breath = frames(m, np.full(240, 15.0), at, t0=1.0)  # a(t) rises over 2 s; 4 * 10 * a reaches 30 at a = 0.75
    i = breath.catches[0]
    t_catch = 1.0 + i * DT
    assert t_catch == pytest.approx(1.0 + 1.5, abs=2 * DT)
    assert breath.pain[i] == pytest.approx(30.0, abs=1.0)
    assert breath.pain[-1] < 1.0  # the breath is let out after the catch
    assert [(r["sign"], r["site"], r["positive"]) for r in breath.signs] == [("murphy", "gb", True)]


def test_inspiration_elsewhere_is_a_negative_manoeuvre_at_no_site():
    m = PainModel(Case("c", "C", "s", sites=(MURPHY,)), AMAP)
    m.inspire(0.0)
    r = frames(m, np.full(240, 15.0), AMAP.landmark_body_mm("left_costal_mcl"))
    assert r.pain.max() < 0.1 and not r.catches  # the far tail of the right-sided site only
    assert [(s["sign"], s["site"], s["positive"]) for s in r.signs] == [("murphy", None, False)]


def test_cough_hurts_at_the_site_with_no_press():
    site = Site("a", "right_iliac", (-60.0, 53.0), (20.0, 20.0), 3.0, 2.0, cough=Response(pain=50.0, decay_s=1.0))
    m = PainModel(Case("c", "C", "s", sites=(site,)), AMAP)
    m.cough(0.5)
    r = m.process(np.arange(200) * DT, np.zeros(200), np.full((200, 2), np.nan), np.zeros(200))
    k = int(np.ceil(0.5 / DT))
    assert r.pain[k - 1] == 0.0 and r.pain[k] == pytest.approx(50.0 * np.exp(-(k * DT - 0.5)), rel=1e-6)
    assert REGIONS[r.felt[k]] == "right_iliac"  # felt at the site, the hand is nowhere
    assert [(s["sign"], s["positive"]) for s in r.signs] == [("cough", True)]


def test_taps_are_told_from_light_presses_by_the_force_trace():
    site = Site("a", "right_iliac", (-60.0, 53.0), (20.0, 20.0), 30.0, 1.0,
                percussion=Response(pain=40.0, decay_s=1.0))
    m = PainModel(Case("c", "C", "s", sites=(site,)), AMAP, SignParams(tap_max_n=12.0, tap_max_s=0.25))
    tap = np.r_[np.zeros(4), [2, 5, 6, 5, 2], np.zeros(40)]  # 3 frames >= 3 N: 37 ms
    press = np.r_[np.zeros(4), np.full(60, 8.0), np.zeros(40)]  # 0.75 s light press: not a tap
    hard = np.r_[np.zeros(4), np.full(8, 20.0), np.zeros(40)]  # short but too hard: not a tap
    r = frames(m, np.r_[tap, press, hard], (-60.0, 53.0))
    taps = [s for s in r.signs if s["sign"] == "percussion"]
    assert len(taps) == 1 and taps[0]["positive"] and taps[0]["site"] == "a"
    assert r.pain[taps[0]["i"]] == pytest.approx(40.0, rel=1e-3)
    far = PainModel(Case("c", "C", "s", sites=(site,)), AMAP)
    r2 = frames(far, tap, (60.0, -60.0))  # a tap far from the site: tested nowhere, no pain
    assert [(s["site"], s["positive"]) for s in r2.signs] == [(None, False)] and r2.pain.max() == 0.0


def test_guarding_shows_pain_at_the_lightest_touch():
    site = Site("a", "right_iliac", (-60.0, 53.0), (20.0, 20.0), 10.0, 1.0, guarding=Guarding(onset_n=2.0, pain=35.0))
    m = PainModel(Case("c", "C", "s", sites=(site,)), AMAP)
    r = frames(m, [0.0, 3.0, 4.0, 5.0], (-60.0, 53.0))
    assert r.pain.tolist() == pytest.approx([0.0, 17.5, 35.0, 35.0])
    assert [(s["sign"], s["positive"]) for s in r.signs] == [("guarding", False), ("guarding", True)]


def test_rest_pain_without_a_touch_and_a_spreading_threshold():
    case = Case("c", "C", "s", abdomen=WholeAbdomen(30.0, 1.0, False, threshold_end_n=10.0, grow_s=100.0),
                rest=RestPain(25.0, "umbilical"))
    m = PainModel(case, AMAP)
    untouched = frames(m, [0.0], (0.0, 0.0))
    assert untouched.pain[0] == 25.0 and REGIONS[untouched.felt[0]] == "umbilical"
    early, late = frames(m, [20.0], (0.0, 0.0), t0=0.0), frames(m, [20.0], (0.0, 0.0), t0=100.0)
    assert early.pain[0] == 25.0 and late.pain[0] == pytest.approx(25.0 + 10.0)


def test_scaled_case_hurts_the_same_at_scaled_force():
    case = shipped_cases()["appendicitis"]
    a, b = PainModel(case, AMAP), PainModel(scale_forces(case, 1.5), AMAP)
    f = np.array([2.0, 6.0, 10.0, 20.0])
    assert frames(b, 1.5 * f, (-60.0, 53.0)).pain == pytest.approx(frames(a, f, (-60.0, 53.0)).pain)


# ------------------------------------------------------------------ cases

def test_ten_cases_each_sourced_with_judgement_calls_and_history():
    cases = shipped_cases()
    assert len(cases) == 10
    for c in cases.values():
        assert c.source and c.judgement and c.history is not None, c.name
        assert set(c.signs) <= set(SIGN_NAMES)
        assert all(models and source for _, models, source in c.sign_sources()), c.name
        assert set(c.history.points_to) <= set(REGIONS)
    assert cases["cholecystitis"].signs == ("murphy",)
    assert "cough" in cases["appendicitis_cough"].signs and "guarding" in cases["appendicitis_guarding"].signs
    assert cases["mesenteric_ischaemia"].rest is not None
    assert cases["pancreatitis"].abdomen.threshold_end_n < cases["pancreatitis"].abdomen.threshold_n
    assert cases["cystitis"].tender_regions == ("hypogastric",)


def test_gallbladder_site_is_on_the_maps_own_mid_clavicular_line_under_the_costal_margin():
    for amap in (AMAP, AbdomenMap(column_edges=(0.3, 0.7), row_edges=(0.25, 0.7))):
        model = PainModel(shipped_cases()["cholecystitis"], amap)
        x, y = model._centres[0]
        mcl_x = (amap.columns[0] - 0.5) * amap.size[0]
        subcostal_y = (amap.rows[0] - 0.5) * amap.size[1]
        assert abs(x - mcl_x) <= 3.0 and subcostal_y - 15.0 <= y < subcostal_y  # just above the subcostal line
        assert amap.regions_of_body_mm(np.array([[x, y]]))[0] == REGIONS.index("right_hypochondrium")


BASE = 'name = "t"\ntitle = "T"\nsummary = "s"\n[[site]]\nname = "a"\nregion = "right_iliac"\n' \
       'spread_mm = [20.0, 20.0]\nonset_n = 3.0\ngain = 2.0\n'


@pytest.mark.parametrize("text,key,words", [
    (BASE + "landmark = \"nipple\"\n", "site[0].landmark", "not a landmark"),
    (BASE + "centre_mm = [0, 0]\nlandmark = \"umbilicus\"\n", "site[0].landmark", "not both"),
    (BASE + "[site.inspiration]\nmin_force_n = 5\ngain = 2\n", "site[0].inspiration.catch_pain", "missing"),
    (BASE + "[site.inspiration]\nmin_force_n = 5\ngain = 2\ncatch_pain = 40\nbreath = 1\n",
     "site[0].inspiration.breath", "unknown key"),
    (BASE + "[site.cough]\npain = 500\ndecay_s = 1\n", "site[0].cough.pain", "out of range"),
    (BASE + "[site.percussion]\npain = 40\n", "site[0].percussion.decay_s", "missing"),
    (BASE + "[site.guarding]\nonset_n = \"low\"\npain = 30\n", "site[0].guarding.onset_n", "expected a number"),
    (BASE + "[site.cough]\npain = 40\ndecay_s = 1\nsource = \"\"\n", "site[0].cough.source", "non-empty"),
    (BASE + "[rest]\npain = 30\nregion = \"belly\"\n", "rest.region", "not a region"),
    (BASE + "[history]\nage = 30\nsex = \"x\"\ncomplaint = \"c\"\nduration = \"d\"\n", "history.sex", "allowed"),
    (BASE + "[history]\nage = 30.5\nsex = \"male\"\ncomplaint = \"c\"\nduration = \"d\"\n", "history.age", "whole"),
    (BASE + "[history]\nage = 30\nsex = \"male\"\ncomplaint = \"c\"\nduration = \"d\"\npoints_to = [\"x\"]\n",
     "history.points_to", "list of regions"),
    (BASE + "[abdomen]\nthreshold_n = 30\ngain = 1\ngrow_s = 60\n", "abdomen.threshold_end_n", "go together"),
    ("judgement = 3\n" + BASE, "judgement", "list of non-empty strings"),
])
def test_malformed_new_case_keys_name_file_and_key(tmp_path: Path, text, key, words):
    with pytest.raises(CaseError) as info:
        parse_case(text, tmp_path / "bad.toml")
    assert info.value.key == key and words in str(info.value) and "bad.toml" in str(info.value)
    assert "\n" not in str(info.value)


# ------------------------------------------------------------------ press files

def play(tmp_path: Path, case: str, trainee):
    config = Config()
    clock = VirtualClock()
    src = open_source(config, "emulator", clock=clock)
    src.start()
    engine = new_exam(config, src, shipped_cases()[case], clock=clock, data_dir=tmp_path)
    with engine:
        engine.run_virtual(trainee)
    src.close()
    return engine.debrief.to_dict()


def press_file(tmp_path: Path, text: str, name: str = "presses.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return load_trainee(path, AMAP)


MURPHY_FILE = '''answer = "right_hypochondrium"
[[press]]
landmark = "{side}_costal_mcl"
force_n = 15.0
rise_s = 0.5
hold_s = 3.0
inspire = {inspire}
'''


@pytest.mark.parametrize("side,inspire,positive,catch", [
    ("right", "true", True, True), ("left", "true", False, False), ("right", "false", False, False)])
def test_murphy_positive_right_negative_left_and_no_catch_without_inspiration(tmp_path, side, inspire, positive,
                                                                              catch):
    d = play(tmp_path, "cholecystitis", press_file(tmp_path, MURPHY_FILE.format(side=side, inspire=inspire)))
    assert d["signs"]["murphy"]["positive"] is positive
    assert d["signs"]["murphy"]["elicited"] is (side == "right" and inspire == "true")
    assert any(e["kind"] == "catch" for e in d["pain_events"]) is catch
    tested = [m for m in d["manoeuvres"] if m["sign"] == "murphy"]
    assert len(tested) == (inspire == "true")  # the left-sided manoeuvre is kept, as negative
    if side == "right" and catch:
        assert tested[0]["region"] == "right_hypochondrium" and tested[0]["force_n"] == pytest.approx(15.0, abs=1.0)


def test_cough_and_taps_elicit_their_signs_with_no_deep_press(tmp_path):
    cough = press_file(tmp_path, 'answer = "right_iliac"\nask_first = true\n[[cough]]\n', "cough.toml")
    d = play(tmp_path, "appendicitis_cough", cough)
    assert d["signs"]["cough"] == {"elicited": True, "positive": True} and d["asked_first"] is True
    assert max(f for _, f in d["force"]) < 3.0  # not even a touch
    taps = 'answer = "right_iliac"\n[[tap]]\nregion = "right_iliac"\ncount = 4\n'
    for case in ("appendicitis", "appendicitis_guarding", "peritonitis"):
        d = play(tmp_path, case, press_file(tmp_path, taps, "taps.toml"))
        assert d["signs"]["percussion"] == {"elicited": True, "positive": True}, case
        assert d["max_force_n"] < 8.0 and d["asked_first"] is False
    # no percussion tenderness in that case
    d = play(tmp_path, "appendicitis_cough", press_file(tmp_path, taps, "taps.toml"))
    assert all(not m["positive"] for m in d["manoeuvres"])


def test_items_run_in_the_order_the_file_lists_them(tmp_path):
    t = press_file(tmp_path, '[[press]]\nregion = "epigastric"\nforce_n = 8\n[[cough]]\n[[tap]]\nregion = '
                             '"right_iliac"\ncount = 2\n[[press]]\nregion = "umbilical"\nforce_n = 8\ninspire = true\n')
    presses = t.presses
    assert AMAP.region_at(presses[0].x_mm, presses[0].y_mm) == "epigastric"
    assert [kind for _, kind in t.actions] == ["cough", "inspire"]
    cough_t = t.actions[0][0]
    assert presses[0].end_s < cough_t < presses[1].start_s < presses[2].start_s < presses[3].start_s
    assert AMAP.region_at(presses[3].x_mm, presses[3].y_mm) == "umbilical"
    assert t.actions[1][0] == pytest.approx(presses[3].start_s + presses[3].rise_s)


@pytest.mark.parametrize("text,key", [
    ('ask_first = "yes"\n[[cough]]\n', "ask_first"),
    ('asks_first = true\n[[cough]]\n', "asks_first"),
    ('[[press]]\nregion = "umbilical"\nforce_n = 8\ninspire = 1\n', "press[0].inspire"),
    ('[[press]]\nregion = "umbilical"\nforce_n = 8\nbreathe = true\n', "press[0].breathe"),
    ('[[tap]]\nregion = "umbilical"\ncount = 0\n', "tap[0].count"),
    ('[[tap]]\nregion = "umbilical"\nforce_n = -1\n', "tap[0].force_n"),
    ('[[tap]]\nregion = "navel"\n', "tap[0].region"),
    ('[[tap]]\nlandmark = "nipple"\n', "tap[0].landmark"),
    ('[[cough]]\nloud = true\n', "cough[0].loud"),
    ('[[cough]]\nstart_s = "soon"\n', "cough[0].start_s"),
    ('answer = "none"\n', "press"),
])
def test_malformed_press_file_keys_give_one_line_naming_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad_presses.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TraineeError) as info:
        load_trainee(path, AMAP)
    msg = str(info.value)
    assert msg.startswith(f"{path}: {key}") and "\n" not in msg


@pytest.mark.parametrize("case", sorted(shipped_cases()))
def test_every_case_plays_with_the_systematic_trainee(tmp_path, case):
    c = shipped_cases()[case]
    d = play(tmp_path, case, make_trainee("systematic", c, AMAP))
    assert d["verdict"] == "pass", [i for i in d["checklist"] if not i["passed"]]
    assert d["asked_first"] is True and d["answer"]["correct"] is True
    assert next(i for i in d["checklist"] if i["id"] == "asked_first")["passed"]
    assert not any(e["kind"] == "rebound" for e in d["pain_events"])  # no rapid release
    for sign in c.signs:  # every sign the case models is tested, and shows, by the gentle tests
        if sign != "rebound":
            assert d["signs"][sign] == {"elicited": True, "positive": True}, (case, sign)
    assert d["max_force_n"] < Config().teaching.safe_limit_n
