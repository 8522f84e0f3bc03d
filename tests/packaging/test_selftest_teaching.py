"""The self-test's teaching check: the cases load and the voice profile resolves, or a clear FAIL."""

from __future__ import annotations

import dataclasses

from robopatient.config import Config
from robopatient.selftest import checks as selftest


def teaching(**kw) -> Config:
    cfg = Config()
    return dataclasses.replace(cfg, audio=dataclasses.replace(cfg.audio, backend="none"),
                               teaching=dataclasses.replace(cfg.teaching, **kw))


def test_teaching_check_passes_with_the_shipped_cases_and_the_preset():
    r = selftest.check_teaching(teaching(), "teach")
    assert r.outcome == "PASS", r
    assert "appendicitis" in r.detail and "3 pain-level sounds" in r.detail


def test_teaching_check_is_skipped_in_study_mode():
    assert selftest.check_teaching(teaching(), "study").outcome == "SKIP"


def test_a_missing_or_wrong_voice_profile_fails_naming_the_file(tmp_path):
    missing = tmp_path / "female.json"
    r = selftest.check_teaching(teaching(profiles={"female": str(missing)}), "teach")
    assert r.outcome == "FAIL" and str(missing) in r.detail and r.remedy
    missing.write_text('{"schema": "robopatient.voice_profile/1", "voice": "male", "points": []}')
    r = selftest.check_teaching(teaching(profiles={"female": str(missing)}), "teach")
    assert r.outcome == "FAIL" and "female.json" in r.detail


def test_an_unknown_case_or_voice_fails():
    r = selftest.check_teaching(teaching(case="gout"), "teach")
    assert r.outcome == "FAIL" and "gout" in r.detail
    r = selftest.check_teaching(teaching(voice="child"), "teach")
    assert r.outcome == "FAIL" and "'child'" in r.detail
