"""Link loss mid-trial, and resuming with the same agent and random state (in process)."""

from __future__ import annotations

import json

import pytest

from robopatient.clock import VirtualClock
from robopatient.session import logs
from robopatient.session.autopilot import Autopilot, load_participants
from robopatient.session.create import resume_session
from robopatient.sources import open_source


def test_unplug_mid_trial_pauses_and_repeats_the_trial_and_keeps_what_was_written(tmp_path, helpers):
    config = helpers.short_config(voices=["male"], familiarisation_trials=0, trials_per_voice=3,
                                  break_after_trial=0)
    engine, source, pilot = helpers.virtual_session(config, tmp_path)
    seen, prefix, unplugged = [], None, False
    while engine.step():
        snap = engine.snapshot()
        seen.append((snap.state, snap.paused_reason, snap.link))
        if not unplugged and snap.seq == 2 and snap.state == "trigger":
            prefix = (engine.folder / logs.TRIALS).read_bytes()
            source.emulator.unplug(2.0)  # the cable is pulled after the sound, before the answer
            unplugged = True
        engine.clock.advance(0.05)
        pilot.poll(engine.clock.now())
    engine.close()
    source.close()
    rows = logs.read_trials(engine.folder).rows
    assert [(r["seq"], r["attempt"], r["valid"]) for r in rows] == \
           [("1", "1", "1"), ("2", "1", "0"), ("2", "2", "1"), ("3", "1", "1")]
    assert rows[1]["flags"] == "disconnect" and rows[1]["learned"] == "0" and rows[1]["reward"] == ""
    assert rows[1]["trigger_frame"] != ""  # the sound had played; the trial still does not count
    assert ("paused", "link lost", "disconnected") in seen
    assert (engine.folder / logs.TRIALS).read_bytes().startswith(prefix)
    events = [json.loads(x) for x in (engine.folder / logs.EVENTS).read_text().splitlines()]
    link = [e["state"] for e in events if e["kind"] == "link"]
    assert link[:3] == ["connected", "disconnected", "connected"]
    # The repeat is a fresh attempt of the same planned trial.
    assert (rows[2]["target_n"], rows[2]["track"]) == (rows[1]["target_n"], rows[1]["track"])


@pytest.mark.parametrize("agent", ["interactive"])
def test_resume_continues_with_the_same_agent_and_random_state(tmp_path, helpers, agent):
    """Stop a session mid-way (its process would have died), resume it with a fresh source,
    clock and agent objects: it makes exactly the choices of the session that never stopped."""
    config = helpers.short_config(agent=agent, voices=["male"], familiarisation_trials=1, trials_per_voice=10,
                                  break_after_trial=5, break_s=2.0)
    whole, s1, p1 = helpers.virtual_session(config, tmp_path / "whole")
    whole.run_virtual(p1)
    whole.close()
    s1.close()

    part, s2, p2 = helpers.virtual_session(config, tmp_path / "part")
    part.run_virtual(p2, max_steps=200)  # ~6 trials in; the worker had committed some of them
    n_before = len(logs.read_trials(part.folder).rows)
    s2.close()  # no close(): nothing more is written, as after a crash
    logs.FOLDER_LOCK.release(part.folder)  # ... and a crashed process's folder lock goes with it
    assert 2 <= n_before < 11

    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    resumed = resume_session(part.folder, source, clock=clock)
    assert resumed.machine.position == (n_before, 1)
    pilot = Autopilot(resumed, source, load_participants(["parametric"]))
    resumed.run_virtual(pilot)
    resumed.close()
    source.close()
    cols = ("seq", "voice", "phase", "target_n", "track", "action", "probs", "amplitude", "pitch", "answer",
            "reward", "updated")
    got = [[r[c] for c in cols] for r in logs.read_trials(part.folder).rows]
    want = [[r[c] for c in cols] for r in logs.read_trials(whole.folder).rows]
    assert got == want
    assert {r["run"] for r in logs.read_trials(part.folder).rows} == {"1", "2"}
