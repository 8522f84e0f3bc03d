"""The session check, the guard around every check, and the command itself (table, JSON, exit codes)."""

from __future__ import annotations

import dataclasses

import pytest

from robopatient.config import Config
from robopatient.selftest import checks


def test_short_autopilot_session_passes_and_its_log_reads_back():
    config = Config()
    r = checks.check_session(config)
    assert r.outcome == "PASS", r
    assert f"{config.selftest.session_trials} autopilot trials" in r.detail
    assert "samples read back" in r.detail


def test_short_session_config_changes_only_the_length():
    config = Config()
    config = dataclasses.replace(config, session=dataclasses.replace(config.session, voices=["female", "male"]))
    short = checks.short_session_config(config)
    assert short.session.voices == ["female"]
    assert short.session.trials_per_voice == config.selftest.session_trials
    assert short.session.familiarisation_trials == 0
    assert short.session.palpation_s == config.session.palpation_s and short.learning == config.learning
    assert config.session.trials_per_voice == 120  # the caller's config is untouched


def test_invalid_session_settings_fail_with_remedy():
    config = Config()
    config = dataclasses.replace(config, session=dataclasses.replace(config.session, tracks=0))
    r = checks.check_session(config)
    assert r.outcome == "FAIL"
    assert "session.tracks" in r.detail
    assert r.remedy == checks.SESSION_REMEDY


def test_unusable_bank_fails_the_session_too(tmp_path):
    config = Config()
    config = dataclasses.replace(config, audio=dataclasses.replace(config.audio, bank=str(tmp_path)))
    r = checks.check_session(config)
    assert r.outcome == "FAIL" and "cannot start a session" in r.detail


def test_session_that_does_not_finish_in_time_fails():
    config = Config()
    config = dataclasses.replace(config, selftest=dataclasses.replace(config.selftest, session_timeout_s=0.01))
    r = checks.check_session(config)
    assert r.outcome == "FAIL" and "did not finish within" in r.detail


def test_an_unexpected_error_in_a_check_fails_its_rows_and_spares_the_others():
    def broken():
        raise RuntimeError("library missing")

    rows = checks.guarded(["board link", "board rate"], broken)
    assert [r.outcome for r in rows] == ["FAIL", "FAIL"]
    assert "RuntimeError: library missing" in rows[0].detail
    assert rows[0].remedy == checks.BUG_REMEDY
    ok = checks.guarded(["data folder"], checks.check_data_folder, "/tmp", 1)
    assert ok[0].outcome == "PASS"


@pytest.mark.realtime
def test_all_checks_pass_on_the_emulator_exit_0(cli, quick_toml, tmp_path):
    out = cli("selftest", "--source", "emulator", "--audio", "none", "--display", "offscreen",
              "--data-dir", str(tmp_path / "data"), "--config", str(quick_toml))
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split() == ["CHECK", "RESULT", "DETAIL"]
    for name in ("board link", "board rate", "board diagnostics", "audio output", "display",
                 "data folder", "session"):
        row = next(ln for ln in lines if ln.startswith(name + " "))
        assert row.split()[len(name.split())] == "PASS", row
    assert "remedy:" not in out.stdout
    assert "8 of 8 checks passed or skipped; all good." in out.stdout  # teaching: skipped in study mode


@pytest.mark.realtime
def test_a_failure_exits_1_and_prints_its_remedy(cli, quick_toml, tmp_path):
    out = cli("selftest", "--source", "serial", "--port", "/dev/robopatient-no-such-port", "--audio", "none",
              "--display", "offscreen", "--data-dir", str(tmp_path), "--config", str(quick_toml))
    assert out.returncode == 1
    lines = out.stdout.splitlines()
    link = lines.index(next(ln for ln in lines if ln.startswith("board link")))
    assert " FAIL " in lines[link]
    assert lines[link + 1].strip().startswith("remedy: Plug the board")
    assert "failed." in lines[-1]


@pytest.mark.realtime
def test_json_output_lists_every_check(selftest_json, quick_toml, tmp_path):
    rc, results, _ = selftest_json("--audio", "none", "--display", "offscreen", "--data-dir", str(tmp_path),
                                   "--config", str(quick_toml))
    assert rc == 0
    assert list(results) == ["board link", "board rate", "board diagnostics", "audio output", "display",
                             "data folder", "session", "teaching"]
    assert all(set(r) == {"name", "outcome", "detail", "remedy"} for r in results.values())


def test_bad_config_exits_2_naming_the_key(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[selftest]\nsource_seconds = 3\n", encoding="utf-8")
    out = cli("selftest", "--config", str(bad))
    assert out.returncode == 2
    assert "selftest.source_seconds: unknown key" in out.stderr
    assert out.stdout == ""


@pytest.mark.parametrize("line, key", [
    ("source_s = 0", "selftest.source_s: 0.0 is out of range; allowed > 0.0"),
    ("session_trials = 0", "selftest.session_trials: 0 is out of range; allowed >= 1"),
    ("min_free_mb = -1", "selftest.min_free_mb: -1.0 is out of range; allowed >= 0.0")])
def test_meaningless_selftest_settings_exit_2(cli, tmp_path, line, key):
    bad = tmp_path / "bad.toml"
    bad.write_text(f"[selftest]\n{line}\n", encoding="utf-8")
    out = cli("selftest", "--config", str(bad))
    assert out.returncode == 2 and key in out.stderr
