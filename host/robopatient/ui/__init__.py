"""The kiosk's Qt windows (PySide6, pyqtgraph). Nothing outside this package imports it.

    robopatient kiosk [--demo] ...      -> kiosk.run (CLI), KioskController (controller)
    robopatient bench ui [--json]       -> bench.run

Modules, one concern each:
- controller: KioskController(config, source, player, clock=, live_profile=, data_dir=, kiosk=,
  speed=, autopilot_factory=, session_overrides=, agent_factory=): the windows around one session
  engine; `show()`, `start_session(participant_id, first_voice="", config_path="") -> bool`,
  `answer(key, t)`, `pause()/resume()/abort()`, `calibrate()`, `tick()` (display rate),
  `tick_slow()` (console), `quit()`, `dispose()`; VirtualPacer steps a VirtualClock engine.
- participant: ParticipantWindow (face, force bar, prompts, touch buttons; rotation / mirror /
  scale), content_transform; view: ParticipantView, participant_view(snapshot), MappingLine.
- operator: OperatorWindow (set-up, controls, live plot, trials, device, policy, mapping), ConsoleRow.
- calibration: CalibrationWizard (tare, weights per cell, save to the board); calibration_steps:
  the procedure as steps, no Qt.
- feed: ForceFeed (ring buffer filled on the acquisition thread), TappedPipeline, IdleReader.
- face_frames: face levels prepared at screen size in a worker; input: KioskInput (answer keys
  from any window, demo press key, no lone Esc), add_shortcut; screens: pick_screen, place_window.
"""
