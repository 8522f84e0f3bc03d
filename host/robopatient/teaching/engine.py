"""The exam engine: source -> pipeline -> pain model -> face, sounds, coverage -> log, debrief.

The states and where each event leads: `teaching.machine`; what the exam shows: `teaching.snapshot`;
the folder and a ready engine: `teaching.create`. The trainee's answer is a conclusion
(`teaching.conclusion`); the debrief is `teaching.debrief`'s.

Threads as in the study's engine: on the real clock `start()` runs one acquisition thread that
reads the source, runs the pipeline and the pain model and calls `player.trigger` in the call
that processes the frame (never via a UI); disk writes go to one worker thread. On a
VirtualClock nothing is threaded: `step()` runs one iteration, writes run inline.

Exam time (`t_s`) is the device time since the exam began: the same timeline for the board,
the emulator on any clock and a replayed trace.
"""

from __future__ import annotations

import dataclasses
import queue
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Callable

import numpy as np

from robopatient.blocks import Units
from robopatient.clock import Clock, VirtualClock
from robopatient.config import Config, ConfigError
from robopatient.engine_threads import EngineBase, drain
from robopatient.records.samples import samples_csv
from robopatient.sources.base import Source
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import Case, scale_forces
from robopatient.teaching.conclusion import Conclusion
from robopatient.teaching.debrief import Debrief, ExamFrames, compute_debrief
from robopatient.teaching.exam_log import ExamLog
from robopatient.teaching.machine import TABLE, TERMINAL, ExamInput, ExamState, Input
from robopatient.teaching.pain import PainModel, SignParams
from robopatient.teaching.presses import segment
from robopatient.teaching.reactions import Follower, LevelTracker, due_sounds, pain_event
from robopatient.teaching.signs import asked_first, manoeuvres
from robopatient.teaching.snapshot import ExamSnapshot, build_snapshot
from robopatient.teaching.voice_profile import VoiceProfile, profile_for

FLUSH_S = 0.5  # samples reach the disk (fsync'd) at least this often


@dataclass(frozen=True)
class ExamEvent:
    t_s: float  # exam time
    kind: str  # state, pain, input, link, tared, error
    data: dict[str, Any] = field(default_factory=dict)


class ExamEngine(EngineBase[ExamEvent]):
    log: ExamLog

    def __init__(self, config: Config, source: Source, case: Case, log: ExamLog, *, player=None,
                 mode: str = "practice", trainee_id: str = "", clock: Clock | None = None, pipeline=None,
                 profile: VoiceProfile | None = None):
        super().__init__("exam", config, source, log, clock, pipeline, player, worker_name="writer",
                         on_error=self._listener_failed)
        self.teaching = config.teaching
        self.case = case
        self.mode = mode
        self.trainee_id = trainee_id
        self.map = AbdomenMap.from_config(self.teaching.abdomen)
        # A stiffer phantom needs more force for the same depth: the case's forces follow it.
        self.model = PainModel(scale_forces(case, self.teaching.force_scale), self.map,
                               SignParams.from_config(self.teaching))
        self.levels = LevelTracker(self.teaching.levels, self.teaching.rearm_drop, self.teaching.refractory_s)
        self.face = Follower(config.face.smoothing_s)
        player = self.player
        self.voice = exam_voice(config, player)
        self.profile = profile or profile_for(self.voice, self.teaching.profiles)
        if player.voice != self.voice:
            player.set_voice(self.voice)
        # Pre-rendered here, at exam start: the trigger at a crossing only indexes a table.
        self.sounds = self.profile.level_sounds(player.bank, self.teaching.levels)
        self.variants = [player.prepare(*self.sounds[name]) for name in self.levels.names]
        self.state = ExamState.READY
        self.recovered: list[Path] = []  # exams create.new_exam found interrupted and marked
        self.skipped: list[str] = []  # exam folders create.new_exam could not judge (malformed): why
        self.error = ""
        self.debrief: Debrief | None = None
        self._inputs: queue.SimpleQueue[Input] = queue.SimpleQueue()
        self._held: list[Input] = []  # inputs that wait for the tare
        self._event_batch: list[dict[str, Any]] = []
        self._sample_batch: list[bytes] = []
        self._last_flush = 0.0
        self._t0_device: float | None = None
        self._t_last = 0.0
        self._t_done: float | None = None
        # The frames of the press under way (live coverage counts a press once it is released).
        self._press: tuple[np.ndarray, ...] = (np.empty(0), np.empty(0), np.empty(0, dtype=np.int64), np.empty(0))
        self._frames: list[tuple[np.ndarray, ...]] = []
        self.pain_events: list[dict[str, Any]] = []
        self.triggers: list[Any] = []  # audio Triggers of the pain events, in order
        self.sign_records: list[dict[str, Any]] = []  # every test of a sign (pain.py), with exam time
        self.asks: list[float] = []  # exam times the trainee asked where it hurts
        self._caption: tuple[str, float] = ("", 0.0)
        self._pointing: tuple[str, ...] = ()
        self._covered: tuple[set[str], set[str]] = (set(), set())  # region names palpated light, deep
        # force, cop, region index, raw pain
        self._latest: tuple[float, tuple[float, float] | None, int | None, float] = (1.0, None, None, 0.0)
        self._pending: list[Any] = []  # writes in flight on the writer thread
        self._snapshot: ExamSnapshot | None = None

    # ================================================================ inputs (any thread)

    def begin(self) -> None:
        self._inputs.put(Input(ExamInput.BEGIN))

    def done(self) -> None:
        self._inputs.put(Input(ExamInput.DONE))

    def answer(self, conclusion: Conclusion | str | list[str] | None, signs: tuple[str, ...] | list[str] = ()) -> None:
        """The trainee's conclusion: a Conclusion, or its forms ("none" or None, a region, a list
        of regions, "generalised") with the signs named; ConclusionError (a ValueError) if not."""
        self._inputs.put(Input(ExamInput.ANSWER, Conclusion.parse(conclusion, signs)))

    def abort(self) -> None:
        self._inputs.put(Input(ExamInput.ABORT))

    def inspire(self) -> None:
        """Ask the patient to breathe in (Murphy's sign: with a hand held under the costal margin)."""
        self._inputs.put(Input(ExamInput.INSPIRE))

    def cough(self) -> None:
        """Ask the patient to cough (cough tenderness: no press needed)."""
        self._inputs.put(Input(ExamInput.COUGH))

    def ask(self) -> None:
        """Ask the patient where it hurts (before touching, as taught); begins the exam if need be."""
        self._inputs.put(Input(ExamInput.ASK))

    # ================================================================ running

    def start(self) -> None:
        if self._started:
            return
        self._started = True
        self.event("state", state=self.state.value, case=self.case.name, mode=self.mode, voice=self.voice,
                   sounds={k: list(v) for k, v in self.sounds.items()}, profile=self.profile.source)
        needs_tare = self.teaching.tare_at_start and self.source.units is not Units.NEWTONS
        if needs_tare:
            self.pipeline.start_tare()
            self._taring = True
        self._publish()
        if not self.virtual:
            self._threads.start(self._run)

    def step(self) -> bool:
        """One iteration (virtual clock, or a caller driving a real clock). False at the end."""
        if not self._started:
            self.start()
        self._iteration(0.0)
        return self.state not in TERMINAL

    def run_virtual(self, trainee=None, max_steps: int | None = None) -> None:
        """Advance the virtual clock and step until the exam ends; `trainee` drives it."""
        clock = self.clock
        if not isinstance(clock, VirtualClock):
            raise RuntimeError("run_virtual needs a VirtualClock; call start() on the real clock")
        steps = 0
        while self.step():
            if trainee is not None:
                trainee.poll(self)
            clock.advance(self.teaching.virtual_step_s)
            steps += 1
            if max_steps is not None and steps >= max_steps:
                break

    def close(self) -> None:
        """Stop the thread, write what is pending; an exam that did not end is marked interrupted."""
        self._threads.stop_acquisition()
        self._write(self._flush_job(), wait=True)
        if self.state not in TERMINAL:
            self.log.mark_interrupted("the exam was closed before it ended", state=self.state.value)
        self._threads.shutdown()
        self._close_player()

    def snapshot(self) -> ExamSnapshot:
        return self._snapshot or self._publish()

    @property
    def t_s(self) -> float:
        return self._t_last

    @property
    def taring(self) -> bool:
        return self._taring

    # ================================================================ the loop

    def _run(self) -> None:
        try:
            while not self._threads.stop.is_set() and self.state not in TERMINAL:
                self._iteration(0.005)
        except Exception as exc:  # reported, logged; the exam is marked, never silently lost
            self.error = f"{type(exc).__name__}: {exc}"
            self.event("error", message=self.error)
            self.state = TABLE.target(self.state, ExamInput.FAIL) or self.state
            self._finish_aborted(self.error)
        finally:
            self._publish()
            self._threads.ended.set()

    def _iteration(self, timeout: float) -> None:
        raw = self.source.read(timeout)
        self._link_events()
        if raw is not None and len(raw):
            block = self.pipeline.process(raw)
            if self._taring and not self.pipeline.taring:
                self._taring = False
                self.event("tared", calibration=self.pipeline.calibration.as_dict())
            if not self._taring:
                self._frames_in(block)
        elif self.state in (ExamState.EXAMINING, ExamState.ANSWERING) and _finished(self.source):
            self._handle(Input(ExamInput.SOURCE_ENDED))
        self._inputs_in()
        if self.state == ExamState.EXAMINING and self._t_last > self.teaching.max_duration_s:
            self._handle(Input(ExamInput.TIMEOUT))
        self._check_writes()
        now = self.clock.now()
        if now - self._last_flush >= FLUSH_S or self.state in TERMINAL:
            self._last_flush = now
            self._write(self._flush_job(), wait=self.state in TERMINAL)
        self._publish()
        if self.state in TERMINAL:
            self._threads.ended.set()

    def _frames_in(self, block) -> None:
        if self.state == ExamState.READY:
            pressed = np.flatnonzero(block.filtered_n >= self.teaching.touch_min_n)
            if len(pressed):  # the first press begins the exam at that frame
                self._t0_device = float(block.t_device_s[pressed[0]])
                self._handle(Input(ExamInput.BEGIN))
        if self.state not in (ExamState.EXAMINING, ExamState.ANSWERING):
            return
        if self._t0_device is None:
            self._t0_device = float(block.t_device_s[0])
        t = block.t_device_s - self._t0_device
        keep = t >= 0
        if not keep.all():
            block = _slice(block, keep)
            t = t[keep]
        if not len(t):
            return
        force, cop = block.filtered_n, block.cop_mm
        frames = self.model.process(t, force, cop, block.dfdt_n_per_s)
        if self.state == ExamState.EXAMINING:
            self._react(t, frames, cop)  # sounds first: nothing below delays them
            self._cover(t, force, frames.region, frames.pain)
            self._signs_in(t, force, frames)
        self.face.feed(t, frames.pain)
        self._t_last = float(t[-1])
        i = len(t) - 1
        pos = (float(cop[i, 0]), float(cop[i, 1])) if np.isfinite(cop[i]).all() else None
        self._latest = (float(force[i]), pos, int(frames.region[i]), float(frames.pain[i]))
        phase = [self.state.value] * len(t)
        # The debrief judges the pain the examination caused: rest pain (pain out of proportion) is
        # the patient's, not the trainee's; the face, the sounds and the samples keep it.
        exam_pain = np.maximum(frames.pain - self.model.rest_pain, 0.0) if self.model.rest_pain else frames.pain
        self._frames.append((t, force, cop, frames.region, exam_pain, frames.felt))
        self._sample_batch.append(samples_csv(
            block.seq, block.t_device_s, block.t_host_s, block.cells_n, block.total_n, force, block.status, phase,
            extra={"cop_x_mm": cop[:, 0], "cop_y_mm": cop[:, 1], "pain": frames.pain}, header=False))

    def _react(self, t, frames, cop) -> None:
        for i, lvl, kind in due_sounds(self.levels, t, frames):
            self.triggers.append(self.player.trigger(self.variants[lvl]))
            ev = pain_event(self.model, frames, t, cop, i, self.levels.names[lvl], kind)
            self.pain_events.append(ev)
            self.event("pain", event=ev)

    def _signs_in(self, t, force, frames) -> None:
        for r in frames.signs:
            i = r["i"]
            region = int(frames.region[i])
            rec = {**{k: v for k, v in r.items() if k != "i"}, "t_s": round(float(t[i]), 4),
                   "region": REGIONS[region] if region >= 0 else None, "force_n": round(float(force[i]), 2)}
            self.sign_records.append(rec)
            self.event("sign", record=rec)
            if rec["caption"]:
                self._caption = (rec["caption"], float(t[i]))

    def _cover(self, t, force, region, pain) -> None:
        """Live coverage, as the debrief counts it: each press, once released, examines its
        region in its band if held there `dwell_s`."""
        c = self.teaching
        bt, bf, br, bp = (np.concatenate([a, b]) for a, b in zip(self._press, (t, force, region, pain)))
        below = np.flatnonzero(bf < c.touch_min_n)
        if len(below):  # the presses before the last frame below touch are complete
            cut = int(below[-1])
            for p in segment(bt[:cut + 1], bf[:cut + 1], br[:cut + 1], bp[:cut + 1], c):
                if p.band != "intermediate" and p.examines(c.dwell_s):
                    self._covered[0 if p.band == "light" else 1].add(p.region)  # type: ignore[arg-type]
            bt, bf, br, bp = bt[cut:], bf[cut:], br[cut:], bp[cut:]
        self._press = (bt, bf, br, bp)

    def _inputs_in(self) -> None:
        pending = self._held + drain(self._inputs)
        self._held = []
        for inp in pending:
            if self._taring and inp.kind in (ExamInput.BEGIN, ExamInput.ASK):
                self._held.append(inp)  # begins when the tare is done
                continue
            self._handle(inp)

    def _handle(self, inp: Input) -> None:
        """The table says where the input leads; `_act` does what it does on the way. An action
        whose write fails has already ended the exam in ABORTED (`_fail`)."""
        target = TABLE.target(self.state, inp.kind)
        value = inp.value.to_dict() if isinstance(inp.value, Conclusion) else inp.value
        if target is None:
            self.event("input", input=inp.kind.value, value=value, ignored=True, state=self.state.value)
            return
        source = self.state
        self._act(inp)
        self.event("input", input=inp.kind.value, value=value)
        if self.state is source and target is not source:
            self.state = target
            self.event("state", state=target.value)

    def _link_events(self) -> None:
        for ev, _ in self._link.poll(self.source, self.pipeline):
            self.event("link", state=ev.state.value, message=ev.message, gap_s=ev.gap_s)

    # ================================================================ transitions

    def _act(self, inp: Input) -> None:
        """What an input does besides the state change (BEGIN: exam time starts at the next
        frame, or at the pressing frame)."""
        if inp.kind is ExamInput.DONE:
            self._t_done = self._t_last
        elif inp.kind is ExamInput.ANSWER:
            self._finish(inp.value)
        elif inp.kind in (ExamInput.SOURCE_ENDED, ExamInput.TIMEOUT):
            self._finish(None, ended_by=inp.kind.value)
        elif inp.kind is ExamInput.ABORT:
            self._finish_aborted("aborted")
        elif inp.kind is ExamInput.INSPIRE:
            self.model.inspire(self._t_last)
        elif inp.kind is ExamInput.COUGH:
            self.model.cough(self._t_last)
        elif inp.kind is ExamInput.ASK:
            self._asked()

    def _asked(self) -> None:
        """Where does it hurt? The patient points (the map highlights it) and says so."""
        history = self.case.history
        self._pointing = history.points_to if history is not None else ()
        says = (history.says if history is not None and history.says else
                "It hurts here" if self._pointing else "It doesn't really hurt anywhere")
        self.asks.append(self._t_last)
        self._caption = (f'"{says}"', self._t_last)
        self.event("ask", points_to=list(self._pointing), says=says)

    def frames(self) -> ExamFrames:
        """Every frame since the exam began (examining and answering)."""
        if not self._frames:
            return ExamFrames.empty()
        t, f, cop, region, pain, felt = (np.concatenate([p[k] for p in self._frames]) for k in range(6))
        return ExamFrames(t, f, cop, region, pain, felt)

    def _examining_frames(self) -> ExamFrames:
        fr = self.frames()
        end = self._t_done if self._t_done is not None else np.inf
        keep = fr.t_s <= end
        return ExamFrames(fr.t_s[keep], fr.force_n[keep], fr.cop_mm[keep], fr.region[keep], fr.pain[keep],
                          None if fr.felt is None else fr.felt[keep])

    def _finish(self, conclusion: Conclusion | None, ended_by: str = "answer") -> None:
        """The debrief, computed and committed (debrief.json); ABORTED if it cannot be written."""
        frames = self._examining_frames()
        d = compute_debrief(self.case, frames, self.pain_events, conclusion=conclusion, config=self.teaching,
                            duration_s=self._t_done if self._t_done is not None else self._t_last,
                            sign_records=self.sign_records, asked_s=self.asks)
        extra = {**self.patient_findings(frames), "trainee": self.trainee_id, "mode": self.mode, "voice": self.voice,
                 "profile": self.profile.source,
                 "ended_by": ended_by, "folder": str(self.folder),
                 "finished": datetime.now().isoformat(timespec="seconds")}
        debrief = self.debrief = dataclasses.replace(d, extra=extra)
        self._write(self._flush_job(), wait=True)
        self._write(lambda: self.log.write_debrief(debrief.to_dict()), wait=True)

    def patient_findings(self, frames: ExamFrames) -> dict[str, Any]:
        """The debrief's account of the patient besides the checklist: the manoeuvres, asking first."""
        return {"manoeuvres": manoeuvres(self.sign_records),
                "asked_first": asked_first(self.asks, frames.t_s, frames.force_n, self.teaching.touch_min_n),
                "asked_s": [round(a, 3) for a in self.asks]}

    def _finish_aborted(self, reason: str) -> None:
        self._write(self._flush_job(), wait=True)
        self._write(lambda: self.log.mark_interrupted(reason, state=self.state.value), wait=True)

    # ================================================================ events, writes, snapshots

    def event(self, kind: str, **data: Any) -> None:
        ev = ExamEvent(self._t_last, kind, data)
        with self._lock:
            self._event_batch.append({"t_s": round(self._t_last, 4), "kind": kind, **data})
        self._feed.publish(ev)

    def _listener_failed(self, exc: Exception) -> None:  # a listener's bug must not stop the exam
        with self._lock:
            self._event_batch.append({"t_s": self._t_last, "kind": "error", "message": f"listener: {exc!r}"})

    def _flush_job(self) -> Callable[[], None]:
        with self._lock:
            events, self._event_batch = self._event_batch, []
        samples, self._sample_batch = b"".join(self._sample_batch), []

        def job() -> None:
            self.log.append_samples(samples)
            self.log.append_events(events)
        return job

    def _write(self, job: Callable[[], None], wait: bool = False) -> None:
        """Run a disk write (inline on a virtual clock, else on the writer thread). A write that
        fails (disk full, drive gone) ends the exam with the error shown: it is never silent."""
        try:
            if wait:
                self._threads.run(job)
            elif (future := self._threads.submit(job)) is not None:
                self._pending.append(future)
        except OSError as exc:
            self._fail(f"cannot write the exam log: {exc}")

    def _check_writes(self) -> None:
        while self._pending and self._pending[0].done():
            exc = self._pending.pop(0).exception()
            if exc is not None:
                self._fail(f"cannot write the exam log: {exc}")

    def _fail(self, message: str) -> None:
        target = TABLE.target(self.state, ExamInput.FAIL)
        if target is None:  # already aborted
            return
        self.error = message
        self.state = target
        self.event("error", message=message)
        self.event("state", state=self.state.value)
        try:  # the disk may refuse this too; the folder then shows no debrief: interrupted at the next start
            self.log.mark_interrupted(message)
        except OSError:
            pass

    def _publish(self) -> ExamSnapshot:
        force, pos, region, _ = self._latest
        self._snapshot = build_snapshot(
            state=self.state, t_s=self._t_last, force_n=force, pos=pos, region=region, pain=float(self.face.value),
            abdomen=self.map, covered=self._covered, latched=self.levels.latched, level_names=self.levels.names,
            case=self.case, mode=self.mode, status=self.source.status(), taring=self._taring,
            folder=str(self.folder), error=self.error, debrief=self.debrief, caption=self._caption,
            pointing=self._pointing)
        return self._snapshot


def _finished(source: Source) -> bool:
    """A replay source that reached the end of its traces (live sources never finish)."""
    finished = getattr(source, "finished", None)
    return finished is not None and finished.is_set()


def _slice(block, keep: np.ndarray):
    return dataclasses.replace(block, **{f.name: getattr(block, f.name)[keep] for f in dataclasses.fields(block)})


def exam_voice(config: Config, player) -> str:
    voice = config.teaching.voice
    if voice not in player.voices:
        raise ConfigError(f"teaching.voice: {voice!r} is not a voice of the sound bank; voices: "
                          f"{', '.join(player.voices)}")
    return voice
