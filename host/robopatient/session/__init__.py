"""The study session: protocol state machine, crash-safe logs, resume, export and autopilot.

No Qt here: the kiosk (robopatient.ui) drives the engine through this API and polls it.

Creating and resuming (the caller owns the source and the player: it starts and closes them)::

    from robopatient.session import new_session, resume_session
    source = open_source(config, "emulator", clock=clock); source.start()
    player = open_player(config.audio)                      # or None: a silent player, same timing
    engine = new_session(config, source, participant_id="P7",
                         data_dir=None,                      # default config.session.data_dir
                         player=player, clock=clock,         # RealClock (default) or VirtualClock
                         pipeline=None,                      # default make_pipeline(config, source)
                         agent_factory=None,                 # default learning.make_agent
                         voices=None,                        # override the counterbalanced order
                         extra_meta=None)                    # more fields for session.json
    engine = resume_session(folder, source, player=player, clock=clock)   # config from session.json

Running::

    engine.start()              # RealClock: starts the acquisition thread (source -> pipeline ->
                                # machine -> player.trigger on the crossing frame) and the worker
                                # thread (agent updates, policy tables, fsync'd logs)
    engine.step() -> bool       # VirtualClock instead: one iteration; False once the session ended
    engine.run_virtual(autopilot=None, max_steps=None)   # VirtualClock: advance and step to the end
    engine.answer(key, t=None)  # any thread; key as typed ('1' agree, '0' disagree by default:
                                # session.answer_keys); t = host monotonic time of the press
                                # (default: now). Counted only inside the decision window; the
                                # first answer counts, later and early ones are logged; other
                                # keys are logged and ignored.
    engine.pause(message="") / engine.resume() / engine.abort()   # operator; a trial cut short
                                # is logged invalid and repeated (abort: ends; resumable later)
    engine.wait(timeout=None) -> bool  # True once the state is END (real clock)
    engine.close()              # stops the threads, flushes the event log

Watching (thread-safe; the UI polls at display rate, nothing blocks)::

    snap = engine.snapshot()    # SessionSnapshot (snapshot.py), immutable: t, state (a State, str enum:
                                # idle, tare, familiarisation, ready, palpate, trigger, select,
                                # learn, break, voice_switch, paused, end), prompt, voice,
                                # voice_index/n_voices, seq/total, trial/trials_in_phase,
                                # familiarisation, block, target_n, track, force_n (latest
                                # filtered), reached (bar red), countdown_s, answer (this trial),
                                # last_answer, completed, stop_rule_met, agrees_in_window,
                                # forces_n, policy ([force][amplitude][pitch], read-only array),
                                # mapping (learning.MappingRow per force), link, link_message,
                                # paused_reason, aborted, error, folder
    engine.events() -> list[SessionEvent]   # (t, kind, data) drained since the last call; kinds:
                                # run, state, tare, cue, trigger, answer, key, link, trial, error
    engine.add_listener(fn)     # fn(SessionEvent) on the acquisition thread (the stepping thread
                                # on a virtual clock): keep it quick (a Qt signal emit is fine)
    engine.state, engine.folder, engine.plan, engine.voices

Autopilot (a simulated participant on the emulator; session.autopilot)::

    pilot = Autopilot(engine, source, load_participants(["S5_Male.additive.json", "parametric"]))
    engine.run_virtual(pilot)            # or, on the real clock: engine.start(); pilot.start()

Modules: schedule (voice order, blocks, familiarisation, seeds), machine (states and
transitions), engine (the loop and its threads), snapshot (what a display sees), create (new
and resumed sessions, session.json), logs (the session folder and resume), export (reference
format), autopilot, cli_run / cli_resume / cli_export / cli_import (`robopatient session ...`).
"""

from __future__ import annotations

from typing import Any

_LAZY = {
    "new_session": "create", "resume_session": "create", "SessionEngine": "engine",
    "SessionSnapshot": "snapshot", "SessionEvent": "engine", "State": "machine",
    "Autopilot": "autopilot", "load_participants": "autopilot",
}


def __getattr__(name: str) -> Any:
    # The engine pulls in learning and audio: import it only when asked, so that reading a
    # session folder (logs, export, analysis) stays light.
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(f"robopatient.session.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'robopatient.session' has no attribute {name!r}")
