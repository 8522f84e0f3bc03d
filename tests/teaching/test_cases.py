"""Clinical case files: the shipped ones parse; each kind of malformed file gets its named error."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from robopatient.teaching.abdomen import REGIONS
from robopatient.teaching.cases import CaseError, cases_dir, load_case, parse_case, resolve_case, shipped_cases

SHIPPED = ("normal", "appendicitis", "appendicitis_cough", "appendicitis_guarding", "cholecystitis", "cystitis",
           "diverticulitis", "mesenteric_ischaemia", "pancreatitis", "peritonitis")


def test_every_shipped_case_parses_and_says_what_it_models():
    cases = shipped_cases()
    assert set(SHIPPED) <= set(cases)
    for path in cases_dir().glob("*.toml"):
        text = path.read_text(encoding="utf-8")
        assert text.startswith("#") and "source" in text.lower() and "judgement" in text.lower(), path
        assert load_case(path).name == path.stem


def test_shipped_cases_model_their_signs():
    c = shipped_cases()
    assert c["appendicitis"].tender_regions == ("right_iliac",)
    assert c["appendicitis"].rebound is not None and c["appendicitis"].rebound.site == "mcburney"
    assert c["appendicitis"].referred[0].region == "left_iliac"  # Rovsing's sign
    assert c["cholecystitis"].tender_regions == ("right_hypochondrium",)
    gb = c["cholecystitis"].sites[0]  # Murphy's sign is the inspiratory catch, not deep tenderness
    assert gb.inspiration is not None and gb.landmark == "right_costal_mcl" and gb.onset_n > 5
    assert c["diverticulitis"].tender_regions == ("left_iliac",)
    assert c["peritonitis"].tender_regions == REGIONS and c["peritonitis"].rebound.site is None
    assert c["normal"].tender_regions == () and c["normal"].abdomen.threshold_n >= 30


def test_resolve_case():
    assert resolve_case("normal").name == "normal"
    assert resolve_case(str(cases_dir() / "diverticulitis.toml")).name == "diverticulitis"
    assert resolve_case("random", random.Random(1)).name in SHIPPED
    with pytest.raises(CaseError, match="shipped cases: appendicitis"):
        resolve_case("appendix")


GOOD = '''
name = "t"
title = "T"
summary = "s"
[[site]]
name = "a"
region = "right_iliac"
spread_mm = [20.0, 20.0]
onset_n = 3.0
gain = 2.0
'''


def test_the_good_base_parses():
    assert parse_case(GOOD, "t.toml").sites[0].centre_mm is None


@pytest.mark.parametrize("text,key,words", [
    ("name = ", "", "not valid TOML"),
    ("colour = 1\n" + GOOD, "colour", "unknown key; allowed keys: abdomen, history, judgement, name"),
    (GOOD + "colour = 1\n", "site[0].colour", "unknown key; allowed keys: centre_mm, cough, gain"),
    (GOOD.replace('title = "T"\n', ""), "title", "missing"),
    (GOOD.replace('name = "t"', 'name = "Bad Name"'), "name", "lower-case"),
    (GOOD.replace('region = "right_iliac"', 'region = "appendix"'), "site[0].region",
     "allowed: right_hypochondrium"),
    (GOOD.replace("gain = 2.0", "gain = -1.0"), "site[0].gain", "out of range; allowed 0 to 100"),
    (GOOD.replace("gain = 2.0", 'gain = "high"'), "site[0].gain", "expected a number"),
    (GOOD.replace("gain = 2.0", "gain = nan"), "site[0].gain", "out of range"),
    (GOOD.replace("spread_mm = [20.0, 20.0]", "spread_mm = [20.0]"), "site[0].spread_mm", "two numbers"),
    (GOOD.replace("onset_n = 3.0\n", ""), "site[0].onset_n", "missing"),
    (GOOD + "[[site]]\nname = \"a\"\nregion = \"epigastric\"\nspread_mm = [9, 9]\nonset_n = 1\ngain = 1\n",
     "site", "must differ"),
    (GOOD + "[rebound]\nsite = \"zz\"\nmin_force_n = 15\nrate_n_per_s = 100\nnear_spreads = 1\nmemory_s = 1\n"
            "pain = 90\ndecay_s = 0.5\n", "rebound.site", "not a site of this case"),
    (GOOD + "[rebound]\nsite = \"a\"\neverywhere = true\nmin_force_n = 15\nrate_n_per_s = 100\n"
            "near_spreads = 1\nmemory_s = 1\npain = 90\ndecay_s = 0.5\n", "rebound.site", "either site"),
    (GOOD + "[rebound]\nsite = \"a\"\nmin_force_n = 15\n", "rebound.decay_s", "missing"),
    (GOOD + "[[referred]]\nname = \"r\"\nregion = \"left_iliac\"\nspread_mm = [9, 9]\nonset_n = 1\ngain = 1\n"
            "felt_at = \"nowhere\"\n", "referred[0].felt_at", "not a site"),
    (GOOD + "[abdomen]\nthreshold_n = 10\ngain = 1\ntender = \"yes\"\n", "abdomen.tender", "true or false"),
    ('name = "t"\ntitle = "T"\nsummary = "s"\n', "site", "at least one"),
    ('schema = "robopatient.case/9"\n' + GOOD, "schema", "not supported"),
    (GOOD.replace("spread_mm", "centre_mm = [0, 5000]\nspread_mm"), "site[0].centre_mm", "two numbers"),
])
def test_malformed_case_files_name_file_key_and_allowed(tmp_path: Path, text, key, words):
    path = tmp_path / "bad_case.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CaseError) as info:
        load_case(path)
    assert info.value.key == key
    assert str(path) in str(info.value) and words in str(info.value)


def test_unreadable_case_file(tmp_path: Path):
    with pytest.raises(CaseError, match="cannot read the case file"):
        load_case(tmp_path / "missing.toml")
    (tmp_path / "latin1.toml").write_bytes(b"name = \"\xe9\"\n")
    with pytest.raises(CaseError, match="cannot read"):
        load_case(tmp_path / "latin1.toml")
