"""Engine behaviour seen through its API, and the session commands' handling of bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from robopatient import cli
from robopatient.config import ConfigError
from robopatient.session import logs
from robopatient.session.machine import State


def test_snapshot_shows_protocol_learning_and_ignores_unknown_keys(tmp_path, helpers):
    config = helpers.short_config(voices=["male"], familiarisation_trials=1, trials_per_voice=12,
                                  break_after_trial=0)
    engine, source, pilot = helpers.virtual_session(config, tmp_path)
    snaps = []
    while engine.step():
        s = engine.snapshot()
        snaps.append(s)
        if s.state == "select" and s.seq == 3 and not any(e.kind == "key" for e in engine.events()):
            engine.answer("x")  # not in session.answer_keys
        engine.clock.advance(0.1)
        pilot.poll(engine.clock.now())
    snaps.append(engine.snapshot())
    engine.close()
    source.close()
    states = {s.state for s in snaps}  # (learn passes within one step on a virtual clock)
    assert {"tare", "familiarisation", "ready", "palpate", "trigger", "select", "end"} <= states
    fam = [s for s in snaps if s.familiarisation and s.state == "ready"]
    assert fam and fam[0].trials_in_phase == 1 and fam[0].total == 13
    palpate = [s for s in snaps if s.state == "palpate"]
    assert all(not s.reached for s in palpate) and all(s.reached for s in snaps if s.state == "trigger")
    assert all(0 <= s.countdown_s <= config.session.palpation_s for s in palpate)
    last = snaps[-1]
    assert last.state == "end" and last.completed == 13 and not last.error
    # the state is the machine's enum, as the exam snapshot's is; text and JSON show its value
    assert all(isinstance(s.state, State) for s in snaps) and last.state is State.END
    assert f"{last.state}" == "end" and json.dumps({"state": last.state}) == '{"state": "end"}'
    assert last.policy.shape == (4, 4, 4) and not last.policy.flags.writeable
    assert np.allclose(last.policy.sum(axis=(1, 2)), 1.0) and len(last.mapping) == 4
    events = [json.loads(x) for x in (engine.folder / logs.EVENTS).read_text().splitlines()]
    assert any(e["kind"] == "key" and e["key"] == "x" for e in events)
    row3 = logs.read_trials(engine.folder).rows[2]
    assert row3["answer_key"] != "x"


def test_a_failing_commit_ends_the_session_with_the_error_and_keeps_earlier_trials(tmp_path, helpers):
    config = helpers.short_config(voices=["male"], familiarisation_trials=0, trials_per_voice=5,
                                  break_after_trial=0)
    engine, source, pilot = helpers.virtual_session(config, tmp_path)
    while engine.step():
        if engine.snapshot().completed == 2 and (engine.folder / "samples").exists():
            shutil.rmtree(engine.folder / "samples")  # the disk loses the folder: writes fail
        engine.clock.advance(0.1)
        pilot.poll(engine.clock.now())
    engine.close()
    source.close()
    snap = engine.snapshot()
    assert snap.state == "end" and snap.aborted and "FileNotFoundError" in snap.error
    assert len(logs.read_trials(engine.folder).rows) == 2


def test_trigger_force_observation_with_continuous_actions_is_refused(tmp_path, helpers):
    import dataclasses
    config = helpers.short_config()
    config = dataclasses.replace(config, learning=dataclasses.replace(
        config.learning, observation="trigger_force", action_space="continuous", agent="random"))
    with pytest.raises(ConfigError, match="continuous actions must be rendered before the trial"):
        helpers.virtual_session(config, tmp_path)


def _toml(tmp_path, text: str):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return str(p)


SHORT = """[session]
voices = ["male"]
familiarisation_trials = 0
trials_per_voice = 2
break_after_trial = 0
[learning]
agent = "random"
"""


@pytest.mark.parametrize("argv, message", [
    (["session", "run", "--autopilot", "nope.json", "--fast"], r"nope\.json: field '<file>': cannot read"),
    (["session", "run", "--fast"], r"give --participant"),
    (["session", "run", "--fast", "--autopilot", "parametric", "--source", "serial"],
     r"--fast runs on a virtual clock"),
    (["session", "run", "--fast", "--participant", "P1"], r"--fast needs --autopilot"),
    (["session", "run", "--fast", "--participant", "P1", "--config", "CONFIG_BAD"], r"session\.trials: unknown key"),
    (["session", "resume", "NOT_A_SESSION"], r"not a session folder: no session\.json"),
    (["session", "export", "NOT_A_SESSION", "--out", "x"], r"not a session folder"),
    (["session", "import", "NOT_A_SESSION", "--out", "x"], r"no reference voice folders"),
    (["session", "run", "--autopilot", "parametric", "--audio", "sounddevice", "--config", "CONFIG_NODEV"],
     r"audio backend 'none'"),  # an output device that does not exist (or no PortAudio at all)
])
def test_commands_reject_bad_input_with_a_clear_message(tmp_path, capsys, argv, message):
    bad = _toml(tmp_path, "[session]\ntrials = 3\n")
    nodev = tmp_path / "nodev.toml"
    nodev.write_text('[audio]\ndevice = "no-such-device-xyz"\n')
    argv = [a.replace("CONFIG_BAD", bad).replace("CONFIG_NODEV", str(nodev)).replace("NOT_A_SESSION", str(tmp_path))
            for a in argv]
    assert cli.main(argv + (["--out", str(tmp_path / "o")] if argv[1] == "run" else [])) == 2
    assert __import__("re").search(message, capsys.readouterr().err)


def test_run_then_resume_of_a_complete_session(tmp_path, capsys):
    config = _toml(tmp_path, SHORT)
    assert cli.main(["session", "run", "--config", config, "--autopilot", "parametric", "--participant", "P1",
                     "--fast", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out.splitlines()
    folder = out[0].split(" ", 1)[1]
    assert sum(line.startswith("trial ") for line in out) == 2 and out[-1].startswith("END end completed=2/2")
    assert cli.main(["session", "resume", folder]) == 0
    assert "every planned trial is in the log" in capsys.readouterr().out


def test_autopilot_needs_the_emulator_and_one_participant_per_voice(tmp_path, helpers):
    from robopatient.session.autopilot import Autopilot, load_participants
    engine, source, _ = helpers.virtual_session(helpers.short_config(), tmp_path, participants=())
    with pytest.raises(ValueError, match="use the emulator source"):
        Autopilot(engine, object(), load_participants(["parametric"]))
    with pytest.raises(ValueError, match="one participant per voice"):
        Autopilot(engine, source, load_participants(["parametric"] * 3))
    source.close()


def test_a_session_records_its_prior_and_logs_ppo_update_diagnostics(tmp_path, helpers):
    import dataclasses
    import hashlib

    from robopatient.learning.prior import Member, build_prior, save_prior
    table = np.full((4, 4, 4), 0.4)
    table[:, 1, :] = 0.8
    grid = ((5.0, 10.0, 15.0, 20.0), (1.0, 1 / 3, 1 / 9, 1 / 27), (0.7, 0.9, 1.1, 1.3))
    prior_path = tmp_path / "prior.json"
    save_prior(build_prior([Member("A", "male", ("a",), None, table)], grid), prior_path)
    config = helpers.short_config(agent="interactive", voices=["male"], familiarisation_trials=1,
                                  trials_per_voice=4, break_after_trial=0)
    config = dataclasses.replace(config, learning=dataclasses.replace(config.learning, prior=str(prior_path)))
    engine, source, pilot = helpers.virtual_session(config, tmp_path / "data")
    assert "population prior prior.json" in engine.prior_label
    while engine.step():
        engine.clock.advance(0.1)
        pilot.poll(engine.clock.now())
    engine.close()
    source.close()
    meta = logs.read_meta(engine.folder)
    recorded = meta["agent"]["prior"]
    assert recorded["path"] == str(prior_path)
    assert recorded["sha256"] == hashlib.sha256(prior_path.read_bytes()).hexdigest()
    events = [json.loads(x) for x in (engine.folder / logs.EVENTS).read_text().splitlines()]
    updates = [e for e in events if e["kind"] == "update"]
    assert len(updates) == 4 and [e["update"] for e in updates] == [1, 2, 3, 4]  # main trials only
    for e in updates:
        assert e["voice"] == "male" and e["approx_kl"] >= 0 and 0 <= e["clip_fraction"] <= 1
        assert all(np.isfinite(e[k]) for k in ("entropy", "policy_loss", "value_loss"))
    # a resume continues from the checkpoints: the prior file need not exist any more
    from robopatient.clock import VirtualClock
    from robopatient.session.create import resume_session
    from robopatient.sources import open_source
    prior_path.unlink()
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    resumed = resume_session(engine.folder, source, clock=clock)
    assert "population prior prior.json" in resumed.prior_label
    resumed.close()
    source.close()


def test_a_session_without_prior_records_none(tmp_path, helpers):
    config = helpers.short_config(voices=["male"], familiarisation_trials=0, trials_per_voice=1)
    engine, source, _ = helpers.virtual_session(config, tmp_path, participants=())
    engine.close()
    source.close()
    assert logs.read_meta(engine.folder)["agent"]["prior"] is None and engine.prior_label == ""
