"""The kiosk's Qt windows (PySide6, pyqtgraph). Nothing outside this package imports it.

    robopatient kiosk [--demo] ...      -> cli_kiosk.run (CLI), study.controller.KioskController
    robopatient kiosk --mode teach ...  -> teach.kiosk.run_teach, teach.controller.TeachController
    robopatient bench ui [--json]       -> cli_bench.run

Three folders; study and teach never import each other, kiosk imports neither
(tests/unit/test_layers.py):

kiosk/ (shared by both kiosks):
- shell: KioskParts (both windows on their screens, the input filter and timers, the idle reader,
  the calibration wizard, quit and shutdown), VirtualPacer
  (steps a VirtualClock engine), face_or_drawn, close_kiosk_windows, delete_windows.
- console: ConsoleWindow, the base of both consoles (state and message lines, device status,
  the kiosk's close guard, abort and calibrate requests).
- feed: ForceFeed (ring buffer filled on the acquisition thread), TappedPipeline, IdleReader.
- calibration: CalibrationWizard (tare, weights per cell, save to the board); calibration_steps:
  the procedure as steps, no Qt.
- face_frames: face levels prepared at screen size in a worker; input: KioskInput (answer keys
  from any window, demo press key, no lone Esc), add_shortcut; screens: pick_screen, place_window,
  place_kiosk_windows; painted: PaintedScreen (the hand-painted screens' transform, fonts, close
  guard), content_transform, FontCache; device_status: DeviceStatusBox (both consoles); start:
  open_player_or_silent, write_pair (--screenshot) for both modes; display: is there a display.

study/:
- controller: KioskController(config, source, player, clock=, live_profile=, data_dir=, kiosk=,
  speed=, autopilot_factory=, session_overrides=, agent_factory=): the windows around one session
  engine; `show()`, `start_session(participant_id, first_voice="", config_path="") -> bool`,
  `answer(key, t)`, `pause()/resume()/abort()`, `calibrate()`, `tick()` (display rate),
  `tick_slow()` (console), `quit()`, `dispose()`.
- participant: ParticipantWindow (face, force bar, prompts, touch buttons; rotation / mirror /
  scale); view: ParticipantView, participant_view(snapshot), MappingLine.
- operator: OperatorWindow (set-up, controls, live plot, trials, device, policy, mapping), ConsoleRow.

teach/:
- controller: TeachController(config, source, player, clock=, live_profile=, data_dir=, kiosk=,
  speed=, trainee_factory=, wall=): the trainee screen and the instructor console around one exam
  engine per exam; `tick()`, `tick_slow()`, `begin_exam(choice)`, `end_exam()`, `abort()`, `quit()`.
- flow: Screen, FlowEvent, TABLE, TraineeFlow (start -> exam -> answer -> debrief -> start), IdleTimer.
- trainee_window: TraineeWindow (touch targets, the demo's palpation surface), TraineeView.
- console: InstructorConsole (next exam, live map, today's exams, CSV, past debriefs), ExamRow.
- abdomen_paint (MapGeometry, MapView, paint_map), gauge_paint (Bands, paint_gauge), debrief_paint
  (paint_debrief, debrief_lines): painters shared by the trainee screen and the console.
- kiosk: run_teach, `kiosk --mode teach`.
"""
