"""The session engine: source -> pipeline -> machine -> audio trigger, agent, logs.

Threads on the real clock:
- the acquisition thread (`start()`) reads the source, runs the pipeline and the machine, and
  calls `player.trigger` inside the call that processes the crossing frame: a sound never
  waits for the UI, the disk or the agent;
- one worker thread runs everything slow, in order: the agent's update, policy tables, the
  commit of each attempt (fsync'd files), preparing the next attempt (agent.act, variant), and
  event-log writes. The machine waits in `learn` until the commit is done, while the force bar
  keeps moving.
On a VirtualClock nothing is threaded: `step()` runs one iteration and worker jobs run inline,
their results delivered at the next step (so the machine is never re-entered).

Frames on a virtual clock all arrive at the read; their host times are set to when the board
sent them (read time minus their device-time age), so a coarse virtual step still times every
frame, the crossing and the trigger as a real-time run would with an instant link.
"""

from __future__ import annotations

import queue
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any, Callable

import numpy as np

from robopatient.answers import Answer
from robopatient.blocks import LinkState
from robopatient.clock import Clock, VirtualClock
from robopatient.config import Config, LearningConfig
from robopatient.engine_threads import EngineBase, drain
from robopatient.learning import StopRule, build_observation, reward_for
from robopatient.records.mapping import write_mapping
from robopatient.records.samples import SAMPLE_COLUMNS, samples_csv
from robopatient.session import checkpoint, logs
from robopatient.session.machine import Attempt, Event, Input, Machine, Planned, State
from robopatient.session.schedule import MAIN, PlannedTrial
from robopatient.session.seams import AgentFactory, SessionAgent, SessionPipeline, SessionPlayer, SoundHandle
from robopatient.session.snapshot import LearningView, SessionSnapshot, build_snapshot
from robopatient.sources.base import Source


def default_agent_factory(learning_config: LearningConfig, seed: int, name: str | None = None) -> SessionAgent:
    """learning.make_agent, a PPO agent built on first use (torch loads off the start-up path)."""
    from robopatient.learning.factory import deferred_agent
    return deferred_agent(learning_config, seed, name)


@dataclass(frozen=True)
class SessionEvent:
    t: float  # host clock
    kind: str  # state, trigger, answer, cue, link, trial, update (PPO diagnostics), run, error, key
    data: dict[str, Any] = field(default_factory=dict)


class SessionEngine(EngineBase[SessionEvent]):
    log: logs.SessionLog
    pipeline: SessionPipeline
    player: SessionPlayer

    def __init__(self, config: Config, source: Source, log: logs.SessionLog, plan: list[PlannedTrial],
                 start: tuple[int, int] | None, state: dict[str, Any], *, participant_id: str,
                 entropy: list[int], player: SessionPlayer | None = None, clock: Clock | None = None,
                 pipeline: SessionPipeline | None = None, agent_factory: AgentFactory | None = None,
                 completed: int = 0):
        super().__init__("session", config, source, log, clock, pipeline, player)
        self.plan = plan
        self.participant_id = participant_id
        self.entropy = entropy
        learn = config.learning
        self._act_at_crossing = learn.observation != "target"
        factory: AgentFactory = agent_factory or default_agent_factory
        self.voices = list(dict.fromkeys(t.voice for t in plan))
        self.agents: dict[str, SessionAgent] = {}
        self.stop_rules = {}
        self._agent_bytes: dict[str, bytes] = {}  # saved state of agents unchanged since
        for v in self.voices:                      # the last checkpoint (saving costs ~1-5 ms)
            agent = factory(learn, state["seeds"][v])
            blob = state["agents"][v]
            saved = checkpoint.loads(blob) if isinstance(blob, bytes) else blob
            if saved is not None:  # None: a deferred agent never built, still fresh from its seed
                agent.load_state_dict(saved)
            self._agent_bytes[v] = blob if isinstance(blob, bytes) else checkpoint.dumps(blob)
            self.agents[v] = agent
            rule = StopRule.from_config(learn)
            rule.load_state_dict(state["stop_rules"][v])
            self.stop_rules[v] = rule
        self.completed = completed
        self.machine = Machine(config.session, plan, self, start)
        self._inputs: queue.SimpleQueue[Input] = queue.SimpleQueue()
        self._results: queue.SimpleQueue[tuple[Event, Any]] = queue.SimpleQueue()
        self._log_batch: list[dict[str, Any]] = []
        self._last_flush = self.clock.now()
        self._view = LearningView()
        self._snapshot: SessionSnapshot | None = None
        self.machine.link_up = source.status().state == LinkState.CONNECTED

    # ================================================================ public API

    def start(self) -> None:
        """Begin: the tare, then the next trial. On the real clock this starts the threads."""
        if self._started:
            return
        self._started = True
        now = self.clock.now()
        self.event("run", now, run=self.log.run, participant=self.participant_id,
                   virtual=self.virtual, position=list(self.machine.position or []),
                   source=self.source.name, calibration=_calibration(self.pipeline),
                   started=datetime.now().isoformat(timespec="seconds"))
        self.machine.handle(Event.START, now)
        self._publish(now)
        if not self.virtual:
            self._threads.start(self._run)

    def step(self) -> bool:
        """One iteration (virtual clock, or a caller driving a real clock itself). False at the end."""
        if not self._started:
            self.start()
        self._iteration(0.0)
        return self.machine.state != State.END

    def run_virtual(self, autopilot=None, max_steps: int | None = None) -> None:
        """Advance the virtual clock and step until the session ends."""
        clock = self.clock
        if not isinstance(clock, VirtualClock):
            raise RuntimeError("run_virtual needs a VirtualClock; call start() on the real clock")
        step_s = self.config.session.virtual_step_s
        steps = 0
        while self.step():
            now = self.clock.now()
            wake = now + step_s
            if self.machine.deadline is not None:
                wake = min(wake, self.machine.deadline)
            if autopilot is not None:
                due = autopilot.next_due()
                if due is not None:
                    wake = min(wake, due)
            clock.advance(max(wake - now, 1e-4))
            if autopilot is not None:
                autopilot.poll(self.clock.now())
            steps += 1
            if max_steps is not None and steps >= max_steps:
                break

    def answer(self, key: str, t: float | None = None) -> None:
        """A key press (any thread). Unknown keys are logged and ignored."""
        t = self.clock.now() if t is None else float(t)
        value = self.config.session.answer_keys.get(str(key))
        # value None: not an answer key (logged, never given to the machine)
        self._inputs.put(Input(t, Event.ANSWER, key=str(key), value=Answer(value) if value is not None else None))

    def pause(self, message: str = "") -> None:
        self._inputs.put(Input(self.clock.now(), Event.PAUSE, message=message))

    def resume(self) -> None:
        self._inputs.put(Input(self.clock.now(), Event.RESUME))

    def abort(self) -> None:
        self._inputs.put(Input(self.clock.now(), Event.ABORT))

    def snapshot(self) -> SessionSnapshot:
        return self._snapshot or self._publish(self.clock.now())

    @property
    def prior_label(self) -> str:
        """'' or the population prior the agents started from (Prior.label), for the operator."""
        sources = [a.prior_source for a in self.agents.values() if a.prior_source]
        return sources[0]["label"] if sources and sources[0] else ""

    @property
    def state(self) -> State:
        return self.machine.state

    def close(self) -> None:
        """Stop the threads and flush the event log; the source and a given player stay open."""
        self._threads.stop_acquisition()
        self._flush_events(force=True)
        self._threads.shutdown()
        self._close_player()
        self.log.close()  # other processes may open the folder now

    # ================================================================ the loop

    def _run(self) -> None:
        try:
            while not self._threads.stop.is_set() and self.machine.state != State.END:
                self._iteration(0.005)
            self._publish(self.clock.now())
        finally:
            self._threads.ended.set()

    def _iteration(self, timeout: float) -> None:
        # "now" is taken before the read: a frame stamped during the read is then never judged
        # after a deadline that passed later than it arrived.
        before = self.clock.now()
        raw = self.source.read(timeout)
        now = self.clock.now() if self.virtual else before
        inputs = self._drain_inputs()
        inputs.extend(self._link_inputs())
        block = None
        if raw is not None and len(raw):
            block = self.pipeline.process(raw)
            if self.virtual:
                block.t_host_s = now - (block.t_device_s[-1] - block.t_device_s)
            else:
                now = max(now, float(block.t_host_s[-1]))
            if self._taring and not self.pipeline.taring:
                self._taring = False
                inputs.append(Input(float(block.t_host_s[-1]), Event.TARED))
                self.event("tared", float(block.t_host_s[-1]), calibration=_calibration(self.pipeline))
        self.machine.feed(block, inputs, now)
        while True:  # worker results (inline jobs on a virtual clock finish within this step)
            results = self._drain_results()
            if not results:
                break
            for kind, payload in results:
                self._deliver(kind, payload, now)
        if not self.virtual and now - self._last_flush > 0.5:
            self._flush_events()
        self._publish(now)
        if self.machine.state == State.END:
            self._flush_events(force=True)
            self._threads.ended.set()

    def _drain_inputs(self) -> list[Input]:
        out = []
        for inp in drain(self._inputs):
            if inp.kind is Event.ANSWER and inp.value is None:
                self.event("key", inp.t, key=inp.key, message="not an answer key")
            else:
                out.append(inp)
        return out

    def _link_inputs(self) -> list[Input]:
        out = []
        for ev, change in self._link.poll(self.source, self.pipeline, was_down=not self.machine.link_up):
            self.event("link", ev.t_host_s, state=ev.state.value, message=ev.message, gap_s=ev.gap_s)
            if change:
                out.append(Input(ev.t_host_s, Event.LINK_LOST if change == "lost" else Event.LINK_BACK,
                                 message=ev.message))
        return out

    def _deliver(self, kind: Event, payload: Any, now: float) -> None:
        if kind is Event.FAIL:
            self.event("error", now, message=payload)
            self.machine.handle(Event.FAIL, now, message=payload)
        elif kind is Event.COMMITTED:
            planned, row = payload
            self.event("trial", now, **row)
            self.machine.handle(Event.COMMITTED, now, planned=planned)
        else:
            self.machine.handle(kind, now, planned=payload)

    def _drain_results(self) -> list[tuple[Event, Any]]:
        return drain(self._results)

    # ================================================================ Effects (called by the machine)

    def play(self, record: Attempt, t: float) -> SoundHandle:
        if record.variant is None:  # the machine sets it at the crossing, before it plays
            raise RuntimeError(f"trial {record.trial.seq}: no sound was prepared")
        return self.player.trigger(record.variant)

    def choose_at_crossing(self, record: Attempt, force_n: float) -> None:
        trial = record.trial
        agent = self.agents[trial.voice]
        decision = agent.act(build_observation(trial.target_n, force_n, self.config.learning))
        self._agent_bytes.pop(trial.voice, None)
        record.decision, record.amplitude, record.pitch = decision, decision.amplitude, decision.pitch
        record.variant = self.player.prepare(trial.track - 1, decision.amplitude, decision.pitch)

    def cue(self, name: str, t: float) -> None:
        try:
            self.player.play_cue(name)
        except KeyError as exc:  # a player without this cue: the protocol goes on, the log says so
            self.event("error", t, message=str(exc))
            return
        self.event("cue", t, name=name)

    def tare(self, t: float) -> None:
        self.pipeline.start_tare()
        self._taring = True
        self.event("tare", t, seconds=self.config.signal.tare_s)

    def prepare(self, index: int, attempt: int) -> None:
        self._submit(Event.PLANNED, lambda: self._job_plan(index, attempt))

    def commit(self, record: Attempt, next_pos: tuple[int, int] | None) -> None:
        with self._lock:
            batch, self._log_batch = self._log_batch, []
        self._submit(Event.COMMITTED, lambda: self._job_commit(record, next_pos, batch))

    def event(self, kind: str, t: float, **data: Any) -> None:
        ev = SessionEvent(t, kind, data)
        with self._lock:
            self._log_batch.append({"t": t, "run": self.log.run, "kind": kind, **data})
        self._feed.publish(ev)

    # ================================================================ worker jobs

    def _submit(self, kind: Event, job: Callable[[], Any]) -> None:
        def run() -> None:
            try:
                result = job()
            except Exception as exc:  # reported to the machine and the log; the session stops
                self._results.put((Event.FAIL, f"{type(exc).__name__}: {exc}"))
                return
            self._results.put((kind, result))

        self._threads.submit(run)

    def _flush_events(self, force: bool = False) -> None:
        with self._lock:
            batch, self._log_batch = self._log_batch, []
        if not batch:
            return
        self._last_flush = self.clock.now()
        if force:
            self._threads.run(lambda: self.log.append_events(batch))
        else:
            self._threads.submit(lambda: self.log.append_events(batch))

    def _job_plan(self, index: int, attempt: int) -> Planned:
        trial = self.plan[index]
        c = self.config.session
        if self.player.voice != trial.voice:  # O(1): every voice was rendered at start
            self.player.set_voice(trial.voice)
        agent = self.agents[trial.voice]
        planned = Planned(index, attempt)
        if trial.phase != MAIN:
            planned.amplitude, planned.pitch = c.familiarisation_amplitude, c.familiarisation_pitch
            planned.variant = self.player.prepare(trial.track - 1, planned.amplitude, planned.pitch)
        elif not self._act_at_crossing:
            decision = agent.act(build_observation(trial.target_n, None, self.config.learning))
            self._agent_bytes.pop(trial.voice, None)
            planned.decision, planned.amplitude, planned.pitch = decision, decision.amplitude, decision.pitch
            planned.variant = self.player.prepare(trial.track - 1, decision.amplitude, decision.pitch)
        if self._view.voice != trial.voice or self._view.policy is None:
            self._update_view(trial.voice)
        return planned

    def _update_view(self, voice: str) -> None:
        agent = self.agents[voice]
        forces = list(self.config.session.targets_n)
        policy = np.asarray(agent.policy_table(forces), dtype=float)
        policy.setflags(write=False)
        self._view = LearningView(voice, policy, tuple(agent.learned_mapping(forces)))

    def _job_commit(self, rec: Attempt, next_pos: tuple[int, int] | None,
                    events: list[dict[str, Any]]) -> tuple[Planned | None, dict[str, Any]]:
        """Reward and learn, write the attempt durably, prepare the next one."""
        self.log.append_events(events)
        trial = rec.trial
        agent, rule = self.agents[trial.voice], self.stop_rules[trial.voice]
        answer = rec.counted_answer
        reward, updated = None, False
        if rec.learns:
            if rec.decision is None:  # a main trial whose sound played was chosen by the agent
                raise RuntimeError(f"trial {trial.seq}: the agent's decision is missing")
            reward = reward_for(answer, self.config.learning)
            updated = bool(agent.feedback(rec.decision, reward))
            if updated and agent.last_update is not None:  # PPO diagnostics (KL, clip fraction, ...)
                self.event("update", self.clock.now(), voice=trial.voice, seq=trial.seq, **agent.last_update)
            self._agent_bytes.pop(trial.voice, None)
            rule.record(answer)
        if rec.valid:
            self.completed += 1
        samples, n = _samples_bytes(rec)
        row = logs.logged_trial(rec, run=self.log.run, t_sound_call_s=self._call_time(rec), onset_s=self._onset(rec),
                                reward=reward, updated=updated, stop_met=rule.met, n_samples=n,
                                wall_time=datetime.now().isoformat(timespec="milliseconds"))
        self.log.commit(row, samples, self._state(next_pos))
        self._update_view(trial.voice)
        write_mapping(self.folder, trial.voice, self._view.mapping, seq=trial.seq, stop_met=rule.met)
        planned = self._job_plan(*next_pos) if next_pos is not None else None
        return planned, {k: getattr(row, k) for k in _TRIAL_EVENT_KEYS}

    def _call_time(self, rec: Attempt) -> float | None:
        """When player.trigger was called (real clock: the Trigger's own monotonic stamp)."""
        if rec.sound is None:
            return None
        return rec.t_sound_call if self.virtual else float(rec.sound.t_trigger)

    def _onset(self, rec: Attempt) -> float:
        """Sound onset on the session's clock (virtual: the call time plus the player's delay)."""
        tr = rec.sound
        if tr is None:
            return float("nan")
        onset = tr.onset_monotonic(timeout=self.config.session.onset_timeout_s)
        if onset is None:
            return float("nan")
        if self.virtual:
            return rec.t_sound_call + (onset - tr.t_trigger)
        return float(onset)

    def _state(self, next_pos: tuple[int, int] | None) -> dict[str, Any]:
        for v, agent in self.agents.items():
            if v not in self._agent_bytes:
                self._agent_bytes[v] = checkpoint.dumps(agent.state_dict())
        return {"format": 2, "position": list(next_pos) if next_pos else None, "completed": self.completed,
                "seeds": {v: self.agents[v].seed for v in self.voices}, "agents": dict(self._agent_bytes),
                "stop_rules": {v: r.state_dict() for v, r in self.stop_rules.items()}}

    # ================================================================ snapshots

    def _publish(self, now: float) -> SessionSnapshot:
        snap = build_snapshot(now, self.machine, self._view, self.stop_rules, self.source.status(),
                              self.config.session, len(self.voices), self.completed, str(self.folder))
        self._snapshot = snap
        return snap


_TRIAL_EVENT_KEYS = ("seq", "attempt", "valid", "voice", "phase", "trial", "target_n", "track", "amplitude",
                     "pitch", "answer", "reward", "flags", "onset_delay_s", "latency_s")


def _samples_bytes(rec: Attempt) -> tuple[bytes, int]:
    parts = [(b, i, j, ph) for b, i, j, ph in rec.samples if j > i]
    if not parts:
        return (",".join(SAMPLE_COLUMNS) + "\n").encode("ascii"), 0

    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(b, name)[i:j] for b, i, j, _ in parts])

    phase = [ph for _, i, j, ph in parts for _ in range(j - i)]
    data = samples_csv(cat("seq"), cat("t_device_s"), cat("t_host_s"), cat("cells_n"), cat("total_n"),
                            cat("filtered_n"), cat("status"), phase)
    return data, len(phase)


def _calibration(pipeline) -> dict[str, Any]:
    return pipeline.calibration.as_dict()
