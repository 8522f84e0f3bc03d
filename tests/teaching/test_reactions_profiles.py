"""Level sounds (refractory, re-arm, rebound), voice profiles (preset, files, a study session's
learned mapping), and presses at a position on the emulator and the live profile."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robopatient.audio.bank import load_bank
from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.signal import make_pipeline
from robopatient.sources import open_source
from robopatient.sources.emulator.profiles import LiveProfile, Presses, press_at
from robopatient.teaching.reactions import Follower, LevelTracker
from robopatient.teaching.voice_profile import (
    ProfileError,
    load_profile,
    preset,
    profile_from_study_session,
    write_profile,
)

from .conftest import teach


def test_levels_sound_once_until_pain_falls_and_respect_the_refractory_time():
    lt = LevelTracker([20, 45, 70], rearm_drop=10, refractory_s=1.0)
    t = np.arange(0, 6, 0.1)
    pain = np.interp(t, [0, 1, 2, 2.5, 3.5, 4, 5, 6], [0, 30, 30, 5, 30, 30, 80, 80])
    got = [(round(float(t[i]), 1), lt.names[lvl]) for i, lvl in lt.feed(t, pain)]
    # mild on the first rise; again after pain fell below 10 (2.5 s); moderate and severe as pain rises
    assert got[0] == (0.7, "mild")
    assert [n for _, n in got] == ["mild", "mild", "moderate", "severe"]
    assert got[1][0] - got[0][0] >= 1.0 - 1e-9
    # escalation is never held back: moderate and severe within a second, as pain crosses 45 and 70
    assert 4.25 < got[2][0] <= 4.4 and 4.75 < got[3][0] <= 4.9


def test_a_level_crossed_again_during_the_refractory_time_waits_a_higher_one_does_not():
    lt = LevelTracker([20, 45, 70], rearm_drop=10, refractory_s=1.0)
    t = np.arange(0, 2, 0.05)
    pain = np.interp(t, [0, 0.2, 0.5, 2], [0, 25, 50, 50])
    got = [(round(float(t[i]), 2), lt.names[lvl]) for i, lvl in lt.feed(t, pain)]
    assert got == [(0.2, "mild"), (0.45, "moderate")]  # the louder sound interrupts the refractory time
    lt = LevelTracker([20, 45, 70], rearm_drop=10, refractory_s=1.0)
    pain = np.interp(t, [0, 0.2, 0.3, 0.5, 2], [0, 25, 5, 25, 25])  # mild, re-armed, mild again at once
    got = [(round(float(t[i]), 2), lt.names[lvl]) for i, lvl in lt.feed(t, pain)]
    assert got == [(0.2, "mild"), (1.2, "mild")]


def test_several_levels_at_once_play_the_highest_and_rebound_plays_severe():
    lt = LevelTracker([20, 45, 70], refractory_s=1.0)
    assert lt.feed(np.array([0.0, 0.01]), np.array([0.0, 90.0])) == [(1, 2)]
    assert lt.feed(np.array([0.02]), np.array([90.0])) == []
    assert lt.names[lt.rebound(0.03)] == "severe"  # at once, whatever the refractory time
    with pytest.raises(ValueError, match="increasing"):
        LevelTracker([20, 20, 70])


def test_face_follower_smooths_with_its_time_constant():
    f = Follower(0.05)
    v = f.feed(np.array([0.0, 0.05]), np.array([100.0, 100.0]))
    assert v == pytest.approx(100.0 * (1 - np.exp(-1.0)))  # first frame sets the start time


def test_preset_uses_the_banks_graded_tracks_louder_with_the_level():
    bank = load_bank()
    sounds = preset("female").level_sounds(bank, [20, 45, 70])
    assert [s[0] for s in sounds.values()] == [bank.level_track("female", lv) for lv in ("mild", "moderate", "severe")]
    amps = [s[1] for s in sounds.values()]
    assert amps == sorted(amps) and amps[-1] == 1.0


def test_profile_files_round_trip_and_refuse_bad_values(tmp_path: Path):
    p = tmp_path / "male.json"
    write_profile(p, preset("male"))
    assert load_profile(p) == preset("male")
    data = json.loads(p.read_text())
    data["points"][0]["pitch"] = 9.0
    p.write_text(json.dumps(data))
    with pytest.raises(ProfileError, match=r"points\[0\]\.pitch"):
        load_profile(p)
    p.write_text('{"schema": "robopatient.voice_profile/1", "voice": "male", "points": [], "tracks": {}}')
    with pytest.raises(ProfileError, match="points"):
        load_profile(p)
    p.write_text("not json")
    with pytest.raises(ProfileError, match="cannot read"):
        load_profile(p)


@pytest.fixture(scope="module")
def study_session(tmp_path_factory) -> Path:
    import subprocess
    import sys
    cfg = tmp_path_factory.mktemp("cfg") / "short.toml"
    cfg.write_text("[session]\nfamiliarisation_trials = 1\ntrials_per_voice = 8\nblock_size = 4\n"
                   "break_after_trial = 0\nvoice_break_s = 2.0\n[learning]\nagent = \"thompson\"\n")
    out = tmp_path_factory.mktemp("sessions")
    run = subprocess.run([sys.executable, "-m", "robopatient", "session", "run", "--config", str(cfg),
                          "--autopilot", "parametric", "--participant", "P2", "--fast", "--quiet", "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return Path(run.stdout.splitlines()[0].split(" ", 1)[1])


@pytest.mark.slow
def test_study_session_mapping_becomes_a_profile_and_voices_an_exam(study_session: Path, tmp_path: Path):
    for voice in ("male", "female"):
        mapping = json.loads((study_session / f"mapping-{voice}.json").read_text())
        assert mapping["schema"] == "robopatient.mapping/1" and len(mapping["rows"]) == 4
        prof = profile_from_study_session(study_session, voice)
        assert [q.pain for q in prof.points] == [5.0 * r["force_n"] for r in mapping["rows"]]  # PI = 5 x F
        assert [(q.amplitude, q.pitch) for q in prof.points] == [(r["amplitude"], r["pitch"]) for r in mapping["rows"]]
    out = tmp_path / "profiles"
    proc = teach("profile", "--from", str(study_session), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["female.json", "male.json"]
    female = load_profile(out / "female.json")
    # an exam voiced by that profile plays the learned (amplitude, pitch) nearest each level's pain
    cfg = tmp_path / "teach.toml"
    cfg.write_text(f'[teaching]\nvoice = "female"\nprofiles = {{female = "{out / "female.json"}"}}\n')
    from robopatient.config import load_config
    from robopatient.teaching.cases import shipped_cases
    from robopatient.teaching.create import new_exam
    config = load_config(cfg)
    clock = VirtualClock()
    src = open_source(config, "emulator", clock=clock)
    src.start()
    engine = new_exam(config, src, shipped_cases()["appendicitis"], clock=clock, data_dir=tmp_path / "ex")
    for level, pain in zip(("mild", "moderate", "severe"), config.teaching.levels):
        point = female.point_for(pain)
        assert engine.sounds[level][1:] == (point.amplitude, point.pitch)
    engine.abort()
    engine.step()
    engine.close()


def test_profile_from_a_session_without_mapping_is_a_clear_error(study_session: Path, tmp_path: Path):
    import shutil
    copy = tmp_path / "old"
    shutil.copytree(study_session, copy)
    (copy / "mapping-male.json").unlink()
    proc = teach("profile", "--from", str(copy), "--out", str(tmp_path / "p"))
    assert proc.returncode == 2 and "mapping-male.json" in proc.stderr and "no learned mapping" in proc.stderr


def _emulated_cop(profile, seconds: float, tare: bool = True) -> tuple[np.ndarray, np.ndarray]:
    config = Config()
    clock = VirtualClock()
    src = open_source(config, "emulator", clock=clock, profile=profile)
    src.start()
    pipe = make_pipeline(config, src)
    if tare:  # (a hand already pressing would be tared away)
        pipe.start_tare(0.5)
    cops, forces = [], []
    for _ in range(int(seconds / 0.05)):
        clock.advance(0.05)
        raw = src.read(0)
        if raw is not None and len(raw):
            b = pipe.process(raw)
            if not pipe.taring:
                cops.append(b.cop_mm)
                forces.append(b.filtered_n)
    src.close()
    return np.concatenate(cops), np.concatenate(forces)


@pytest.mark.parametrize("xy", [(-60.0, -55.0), (0.0, 0.0), (70.0, 40.0)])
def test_emulated_press_at_a_position_has_that_centre_of_pressure(xy):
    profile = Presses([press_at(*xy, peak_n=25.0, start_s=1.0, rise_s=0.3, hold_s=1.0, release_s=0.3)])
    cop, force = _emulated_cop(profile, 3.0)
    firm = force > 15.0
    assert firm.sum() > 50
    assert np.allclose(np.median(cop[firm], axis=0), xy, atol=1.5)


def test_live_profile_takes_a_position_from_the_ui():
    live = LiveProfile(press_target_n=25.0, rise_tau_s=0.1)
    live.set_pressed(True, 50.0, -40.0)
    cop, force = _emulated_cop(live, 2.0, tare=False)
    assert np.allclose(np.median(cop[force > 15.0], axis=0), (50.0, -40.0), atol=1.5)
    live.set_pressed(True)  # no position: stays where it was
    assert np.allclose(live.weights @ np.asarray(Config().plate.cell_positions_mm), (50.0, -40.0))
    fresh = LiveProfile()
    fresh.set_pressed(True)  # never given a position: the plate centre, as before
    assert np.allclose(fresh.weights, 0.25)


def test_command_line_press_profile_takes_a_position():
    from robopatient.sources.emulator.profiles import parse_profile
    cop, force = _emulated_cop(parse_profile("press:25:3@-50,60"), 3.0)
    assert np.allclose(np.median(cop[force > 15.0], axis=0), (-50.0, 60.0), atol=1.5)
    with pytest.raises(ValueError):
        parse_profile("press:25@x,1")


def test_emulate_command_press_at_a_position(emulator, tmp_path: Path):
    """`robopatient emulate --profile live` on a pty: the control line `press X Y` presses there."""
    import time

    from robopatient.config import SerialConfig
    from robopatient.signal import make_pipeline
    from robopatient.sources.serial_source import SerialSource
    emu = emulator("--profile", "live")
    src = SerialSource(SerialConfig(), port=emu.pty)
    src.start()
    try:
        assert emu.send("press 60 -30").startswith("OK")
        pipe = make_pipeline(Config(), src)
        cops, deadline = [], time.monotonic() + 10
        while time.monotonic() < deadline and len(cops) < 40:
            raw = src.read(0.1)
            if raw is not None:
                b = pipe.process(raw)
                cops += [c for c, f in zip(b.cop_mm, b.filtered_n) if f > 15.0]
        assert len(cops) >= 40
        assert np.allclose(np.median(cops, axis=0), (60.0, -30.0), atol=2.0)
    finally:
        src.close()
