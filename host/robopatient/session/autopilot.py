"""Autopilot: a simulated participant who palpates the emulated plate and answers.

Per attempt (random stream (seq, attempt) of the session, so a resumed session replays the
same hands and answers): when the palpation window opens, one press is scripted into the
emulator's force profile - onset, rise to a peak far past the target, hold, release, at a
centre of pressure near the middle (session.autopilot, numbers from the study's traces); if the
sound played, the answer is drawn from the participant model (`learning` simulated participant:
a `robopatient.participant/1` file or a parametric one) when the decision window opens, and the
key is pressed after a log-normal delay - or not at all, at the participant's no-answer rate.

The autopilot only does what a person could: it pushes on the plate (the emulator) and presses
keys (`engine.answer`); it learns the sound that played from the engine's trigger event.
"""

from __future__ import annotations

import heapq
import math
import threading
from pathlib import Path

import numpy as np

from robopatient.answers import Answer
from robopatient.config import AutopilotConfig, PlateConfig
from robopatient.errors import RobopatientError
from robopatient.learning import ParametricParticipant, SimulatedParticipant, load_participant
from robopatient.session.schedule import STREAM_AUTOPILOT, derive_rng
from robopatient.sources.emulator.profiles import Press, cell_weights

PARAMETRIC = "parametric"


def load_participants(specs: list[str]) -> list[SimulatedParticipant]:
    """`parametric[:voice]` or a participant file, per spec (ParticipantFileError on a bad file)."""
    out: list[SimulatedParticipant] = []
    for spec in specs:
        if spec == PARAMETRIC or spec.startswith(PARAMETRIC + ":"):
            voice = spec.partition(":")[2] or "male"
            out.append(ParametricParticipant(id=f"parametric_{voice}", voice=voice, p_no_answer=0.1))
        else:
            out.append(load_participant(Path(spec)))
    if not out:
        raise RobopatientError("the autopilot needs at least one participant (a file or 'parametric')")
    return out


class ScriptedHand:
    """The emulator's force profile: the press scripted for the current attempt (emulator time).
    The profile object stays the same; only its press is swapped (a reference assignment, so
    the emulator thread always sees a whole press)."""

    def __init__(self) -> None:
        self.press: Press | None = None

    def force_at(self, t_s: float) -> np.ndarray:
        press = self.press
        return np.zeros(4) if press is None else press.force_at(t_s)


def draw_press(style: AutopilotConfig, target_n: float, rng: np.random.Generator,
               cell_positions_mm: list[list[float]]) -> tuple[float, float, float, np.ndarray]:
    """(onset s after the window opens, rise s, peak N, cell weights) of one press."""
    onset = style.onset_median_s * math.exp(style.onset_log_sd * rng.standard_normal())
    rise = style.rise_median_s * math.exp(style.rise_log_sd * rng.standard_normal())
    peak = style.peak_median_n * math.exp(style.peak_log_sd * rng.standard_normal())
    short = rng.random() < style.p_short
    # A full press always passes the target (a real one did in 1184 of 1200 trials).
    peak = target_n * (0.5 + 0.4 * rng.random()) if short else max(peak, 1.2 * target_n)
    cop = rng.normal(0.0, style.cop_sd_mm, 2)
    return onset, rise, peak, cell_weights(tuple(cop), cell_positions_mm)


class Autopilot:
    def __init__(self, engine, source, participants: list[SimulatedParticipant],
                 style: AutopilotConfig | None = None, plate: PlateConfig | None = None):
        if not hasattr(source, "emulator"):
            raise RobopatientError("the autopilot presses on the emulated plate: use the emulator source")
        self.engine = engine
        self.source = source
        self.style = style or engine.config.session.autopilot
        self.positions = (plate or engine.config.plate).cell_positions_mm
        voices = engine.voices
        if len(participants) not in (1, len(voices)):
            raise RobopatientError(f"give one participant per voice ({len(voices)}: {', '.join(voices)}) in "
                             f"session order, or one for all; got {len(participants)}")
        self.by_voice = {v: participants[0 if len(participants) == 1 else i] for i, v in enumerate(voices)}
        keys = {v: k for k, v in engine.config.session.answer_keys.items()}
        self.key_for = {"agree": keys["agree"], "disagree": keys["disagree"]}
        self.hand = ScriptedHand()
        source.profile = self.hand
        clock = engine.clock
        self._emulator_t0 = clock.now() - source.emulator.t()  # host time of emulator time 0
        self._sound: dict[tuple[int, int], tuple[float, float]] = {}
        self._rngs: dict[tuple[int, int], np.random.Generator] = {}
        self._due: list[tuple[float, str]] = []
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.presses = 0
        self.keys = 0
        engine.add_listener(self._on_event)

    # ---------------------------------------------------------------- engine events

    def _rng(self, seq: int, attempt: int) -> np.random.Generator:
        key = (seq, attempt)
        if key not in self._rngs:
            self._rngs = {key: derive_rng(self.engine.entropy, STREAM_AUTOPILOT, seq, attempt)}
        return self._rngs[key]

    def _on_event(self, ev) -> None:
        d = ev.data
        if ev.kind == "trigger":
            self._sound[(d["seq"], d["attempt"])] = (d["amplitude"], d["pitch"])
        if ev.kind != "state" or d.get("seq") is None or d.get("attempt") is None:
            return
        key = (d["seq"], d["attempt"])
        trial = self.engine.plan[d["seq"] - 1]
        if d["state"] == "palpate":
            rng = self._rng(*key)
            onset, rise, peak, weights = draw_press(self.style, trial.target_n, rng, self.positions)
            self.hand.press = Press(peak_n=peak, start_s=ev.t + onset - self._emulator_t0, rise_s=rise,
                                    hold_s=self.style.hold_s, release_s=self.style.release_s,
                                    weights=tuple(weights))
            self.presses += 1
        elif d["state"] == "select" and key in self._sound:
            rng = self._rng(*key)
            amplitude, pitch = self._sound.pop(key)
            participant = self.by_voice[trial.voice]
            answer = participant.answer(trial.target_n, amplitude, pitch, rng)
            delay = self.style.answer_median_s * math.exp(self.style.answer_log_sd * rng.standard_normal())
            delay = min(delay, 0.95 * self.engine.config.session.decision_s)
            if answer != Answer.NONE:
                with self._lock:
                    heapq.heappush(self._due, (ev.t + delay, self.key_for[answer]))

    # ---------------------------------------------------------------- key presses

    def next_due(self) -> float | None:
        with self._lock:
            return self._due[0][0] if self._due else None

    def poll(self, now: float) -> None:
        """Press every key due by `now` (virtual clock: stamped with its due time)."""
        while True:
            with self._lock:
                if not self._due or self._due[0][0] > now:
                    return
                t, key = heapq.heappop(self._due)
            self.keys += 1
            self.engine.answer(key, t=t if self.engine.virtual else None)

    def start(self) -> None:
        """Real clock: a thread presses the keys when due."""
        def run() -> None:
            while not self._stop.wait(0.002):
                self.poll(self.engine.clock.now())
        self._thread = threading.Thread(target=run, name="autopilot-keys", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
