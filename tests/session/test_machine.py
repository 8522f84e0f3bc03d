"""The protocol state machine on its own, driven frame by frame (session.machine).

The machine does no I/O; these tests give it the engine's side as a recorder and hand back
what the engine's worker would (a Planned attempt), so each protocol rule is seen directly."""

from __future__ import annotations

import numpy as np
import pytest

from robopatient.config import SessionConfig
from robopatient.session.machine import Input, Machine, Planned, State
from robopatient.session.schedule import build_plan
from robopatient.signal.pipeline import ForceBlock

RATE = 80.0


class Recorder:
    """The Effects of the engine, recorded."""

    def __init__(self):
        self.sounds, self.cues, self.prepared, self.commits, self.events, self.tares = [], [], [], [], [], []

    def play(self, rec, t):
        self.sounds.append((rec.trial.seq, t, rec.crossing.seq))
        return "sound"

    def choose_at_crossing(self, rec, force_n):
        rec.amplitude, rec.pitch, rec.variant = 1.0, 1.0, 0

    def cue(self, name, t):
        self.cues.append(name)

    def tare(self, t):
        self.tares.append(t)

    def prepare(self, index, attempt):
        self.prepared.append((index, attempt))

    def commit(self, rec, next_pos):
        self.commits.append((rec, next_pos))

    def event(self, kind, t, **data):
        self.events.append((kind, t, data))


def block(t0: float, forces: list[float], seq0: int) -> ForceBlock:
    n = len(forces)
    t = t0 + np.arange(n) / RATE
    f = np.asarray(forces, float)
    z = np.zeros((n, 4))
    return ForceBlock(np.arange(seq0, seq0 + n), t, t.copy(), z, f, z, f, np.full((n, 2), np.nan),
                      np.zeros(n), np.zeros((n, 4), np.uint8))


class Driver:
    """Feeds frames of force(t, machine) in blocks of `per_block`, answers worker requests."""

    def __init__(self, config: SessionConfig, voices=("male",), per_block: int = 4):
        self.config = config
        self.plan = build_plan(config, "P1", list(voices))
        self.fx = Recorder()
        self.m = Machine(config, self.plan, self.fx)
        self.t, self.seq, self.per_block = 0.0, 0, per_block
        self.states = []
        self.m.handle("start", 0.0)
        self._serve()

    def _serve(self):
        while self.fx.prepared:
            i, a = self.fx.prepared.pop(0)
            self.m.handle("planned", self.t, planned=Planned(i, a, amplitude=0.5, pitch=0.9, variant=3))
        for rec, nxt in list(self.fx.commits):
            if not getattr(rec, "_served", False):
                rec._served = True
                planned = Planned(*nxt, amplitude=0.5, pitch=0.9, variant=3) if nxt else None
                self.m.handle("committed", self.t, planned=planned)

    def run(self, seconds: float, force=lambda t, m: 0.0, inputs=()):
        """Advance `seconds`; `inputs` are (t, Input kind, key/value) to deliver when due."""
        pending = sorted(inputs, key=lambda x: x.t)
        end = self.t + seconds
        while self.t < end:
            frames = [force(self.t + k / RATE, self.m) for k in range(self.per_block)]
            b = block(self.t, frames, self.seq)
            now = self.t + (self.per_block - 1) / RATE
            due = [x for x in pending if x.t <= now]
            pending = [x for x in pending if x.t > now]
            self.m.feed(b, due, now)
            self._serve()
            if not self.states or self.states[-1] != self.m.state:
                self.states.append(self.m.state)
            self.seq += self.per_block
            self.t += self.per_block / RATE
        return self

    def tared(self):
        self.m.handle("tared", self.t)
        self._serve()
        return self


def cfg(**kw) -> SessionConfig:
    base = dict(voices=["male"], counterbalance=False, familiarisation_trials=0, trials_per_voice=3,
                block_size=3, break_after_trial=0, ready_s=1.0, palpation_s=5.0, decision_s=3.0)
    base.update(kw)
    return SessionConfig(**base)


def ramp_from(t_start: float, slope: float = 20.0):
    """Force 1 N (the floor) until t_start after the palpation window opens, then rising."""
    def f(t, m):
        rec = m.record
        if rec is None or not np.isfinite(rec.t_palpate):
            return 1.0
        return max(1.0, 1.0 + slope * (t - rec.t_palpate - t_start))
    return f


def test_tare_then_ready_palpate_trigger_select_learn():
    d = Driver(cfg()).run(0.5)
    assert d.m.state == State.TARE and d.fx.tares  # waits for the tare
    d.tared().run(12.0, force=ramp_from(1.0))
    assert d.states[:6] == [State.TARE, State.READY, State.PALPATE, State.TRIGGER, State.SELECT, State.READY]
    assert "palpation_start" in d.fx.cues


def test_sound_fires_on_the_first_frame_at_the_target_and_only_once():
    # Rises past the target, falls back below it and rises again: still one sound.
    def force(t, m):
        rec = m.record
        if rec is None or not np.isfinite(rec.t_palpate):
            return 1.0
        x = t - rec.t_palpate
        return 1.0 + 30.0 * max(0.0, np.sin(np.pi * (x - 0.5) / 1.5))
    d = Driver(cfg(trials_per_voice=2), per_block=5).tared().run(20.0, force=force)
    assert len(d.fx.sounds) == 2 and [s[0] for s in d.fx.sounds] == [1, 2]
    rec = d.fx.commits[0][0]
    seqs = np.concatenate([b.seq[i:j] for b, i, j, _ in rec.samples])
    forces = np.concatenate([b.filtered_n[i:j] for b, i, j, _ in rec.samples])
    phases = [p for b, i, j, p in rec.samples for _ in range(j - i)]
    in_window = np.array([p in ("palpate", "trigger") for p in phases])
    first = seqs[np.flatnonzero(in_window & (forces >= rec.trial.target_n))[0]]
    assert rec.crossing.seq == first == d.fx.sounds[0][2]  # the very frame, mid-block
    assert first % d.per_block != 0  # (the crossing was not the first frame of its block)
    assert phases[list(seqs).index(first)] == "palpate" and phases[list(seqs).index(first) + 1] == "trigger"


def test_force_already_above_target_triggers_on_the_first_window_frame():
    d = Driver(cfg(trials_per_voice=1)).tared().run(12.0, force=lambda t, m: 25.0)
    rec = d.fx.commits[0][0]
    palpate = [(b, i, j) for b, i, j, p in rec.samples if p == "palpate"]
    b, i, j = palpate[0]
    assert rec.crossing.seq == int(b.seq[i]) and j == i + 1
    assert rec.crossing.t_host_s >= rec.t_palpate


def test_only_answers_in_the_decision_window_count_and_the_first_wins():
    d = Driver(cfg(trials_per_voice=1)).tared()
    d.run(0.01)
    t_ready = d.m.entered
    select = t_ready + 1.0 + 5.0
    inputs = [Input(t_ready + 2.0, "answer", "0", "disagree"),  # during palpation: too early
              Input(select + 0.5, "answer", "1", "agree"),  # counts
              Input(select + 1.0, "answer", "0", "disagree")]  # later: logged, not counted
    d.run(12.0, force=ramp_from(1.0), inputs=inputs)
    rec = d.fx.commits[0][0]
    assert rec.answer.value == "agree" and rec.answer.t == pytest.approx(select + 0.5)
    assert [a.value for a in rec.later_answers] == ["disagree"] and len(rec.early_answers) == 1
    assert "early_key" in rec.flags and "later_keys" in rec.flags
    counted = [e[2]["counted"] for e in d.fx.events if e[0] == "answer"]
    assert counted == [False, True, False]


def test_an_answer_just_before_the_window_closes_counts_even_if_seen_later():
    d = Driver(cfg(trials_per_voice=1), per_block=40).tared()  # blocks of half a second
    d.run(0.01)
    end = d.m.entered + 1.0 + 5.0 + 3.0
    d.run(12.0, force=ramp_from(1.0), inputs=[Input(end - 0.01, "answer", "1", "agree")])
    assert d.fx.commits[0][0].answer.value == "agree"


def test_no_answer_is_none_and_unreached_trials_skip_select_and_do_not_train():
    d = Driver(cfg(trials_per_voice=2)).tared().run(8.0, force=lambda t, m: 3.0)  # never reaches 5 N
    rec, nxt = d.fx.commits[0]
    assert "unreached" in rec.flags and rec.valid and not rec.learns and nxt == (1, 1)
    assert State.SELECT not in d.states and not d.fx.sounds
    d.run(12.0, force=ramp_from(1.0))
    rec2 = d.fx.commits[1][0]
    assert rec2.learns and rec2.answer is None  # no key: no answer (reward 0.5 in the engine)


def test_unreached_trials_are_repeated_when_configured():
    d = Driver(cfg(trials_per_voice=1, repeat_unreached=True)).tared().run(8.0, force=lambda t, m: 3.0)
    rec, nxt = d.fx.commits[0]
    assert not rec.valid and "repeated" in rec.flags and nxt == (0, 2)
    d.run(12.0, force=ramp_from(1.0))
    assert d.fx.commits[1][0].attempt == 2 and d.fx.commits[1][0].valid


def test_link_loss_mid_trial_invalidates_pauses_and_repeats_after_reconnect():
    d = Driver(cfg(trials_per_voice=1)).tared()
    d.run(0.01)
    t_lost = d.m.entered + 2.0
    d.run(4.0, force=ramp_from(3.0), inputs=[Input(t_lost, "link_lost", message="unplugged")])
    rec, nxt = d.fx.commits[0]
    assert not rec.valid and rec.flags == ["disconnect"] and nxt == (0, 2)
    assert d.m.state == State.PAUSED and d.m.paused_reason == "link lost"
    d.run(1.0, inputs=[Input(d.t + 0.2, "link_back")])
    assert d.m.state == State.READY and d.m.record.attempt == 2
    d.run(10.0, force=ramp_from(1.0))
    assert d.fx.commits[1][0].valid and d.fx.commits[1][0].attempt == 2


def test_break_and_voice_switch_follow_the_plan_with_cues_and_keep_time_over_a_pause():
    c = cfg(voices=["male", "female"], trials_per_voice=2, break_after_trial=1, break_s=4.0,
            voice_break_s=6.0)
    d = Driver(c, voices=("male", "female")).tared()
    d.run(9.5, force=ramp_from(0.5))  # trial 1 done, break started
    assert d.m.state == State.BREAK and d.fx.cues[-1] == "break_start"
    left = d.m.deadline - d.t
    d.run(0.5, inputs=[Input(d.t + 0.1, "pause")])
    assert d.m.state == State.PAUSED and d.m.paused_reason == "paused by the operator"
    d.run(3.0)  # time passes while paused: the break does not end
    assert d.m.state == State.PAUSED
    d.run(0.2, inputs=[Input(d.t + 0.05, "resume")])
    assert d.m.state == State.BREAK and d.m.deadline - d.t == pytest.approx(left - 0.1 - 0.15, abs=0.06)
    d.run(50.0, force=ramp_from(0.5))
    seen = [s for s in d.states if s in (State.BREAK, State.VOICE_SWITCH, State.PAUSED, State.END)]
    assert seen == [State.BREAK, State.PAUSED, State.BREAK, State.VOICE_SWITCH, State.BREAK, State.END]
    assert d.fx.cues.count("break_start") == 2 and "voice_break_start" in d.fx.cues
    assert d.fx.cues[-1] == "session_end" and len(d.fx.commits) == 4


def test_abort_mid_trial_logs_it_invalid_and_ends():
    d = Driver(cfg(trials_per_voice=3)).tared()
    d.run(2.0, force=ramp_from(0.5), inputs=[Input(1.8, "abort")])
    rec, _ = d.fx.commits[0]
    assert not rec.valid and "aborted" in rec.flags
    assert d.m.state == State.END and d.m.aborted


def test_pause_during_the_tare_keeps_the_prepared_trial():
    c = cfg(trials_per_voice=1)
    plan = build_plan(c, "P1", ["male"])
    fx = Recorder()
    m = Machine(c, plan, fx)
    m.handle("start", 0.0)
    m.handle("pause", 0.1, inp=Input(0.1, "pause"))
    assert m.state == State.PAUSED
    m.handle("planned", 0.2, planned=Planned(0, 1, amplitude=1.0, pitch=1.0, variant=0))  # arrives while paused
    m.handle("resume", 0.3, inp=Input(0.3, "resume"))
    assert m.state == State.TARE and len(fx.tares) == 2  # the tare starts again
    m.handle("tared", 2.4)
    assert m.state == State.READY and m.record.planned.index == 0
