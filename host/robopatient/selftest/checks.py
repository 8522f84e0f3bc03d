"""The self-test's checks: board, audio output, display, data folder and a short session.

Each check gives PASS, FAIL (with a remedy) or SKIP (does not apply, or cannot run because an
earlier check failed); `robopatient selftest` (cli_selftest.py) runs them in order and prints the
table. The display check runs Qt in a child process (this program again with `--probe-display`):
Qt aborts the whole process when no platform plugin can start, and the table must still be
printed. Thresholds and durations are in the configuration (`[selftest]`).
"""

from __future__ import annotations

import collections
import dataclasses
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, cast

import numpy as np

from robopatient.answers import Answer
from robopatient.config import AudioBackend, Config, ConfigError, UIConfig
from robopatient.errors import RobopatientError
from robopatient.protocol import CalStatus, Status
from robopatient.signal import make_pipeline
from robopatient.sources import LinkState, SourceStatus, open_source

Outcome = Literal["PASS", "FAIL", "SKIP"]


@dataclass(frozen=True)
class CheckResult:
    name: str
    outcome: Outcome
    detail: str
    remedy: str = ""  # what to do; given for every FAIL

    @property
    def failed(self) -> bool:
        return self.outcome == "FAIL"


def _fail(name: str, detail: str, remedy: str) -> CheckResult:
    return CheckResult(name, "FAIL", detail, remedy)


# --------------------------------------------------------------------------- board

LINK_REMEDY = {
    "serial": "Plug the board into USB and check the cable; close other programs that hold the port "
              "(robopatient monitor, Arduino IDE, serial terminals); name the port with --port "
              "(Windows: COMn in Device Manager; Linux: /dev/ttyUSB0 or /dev/ttyACM0, and add the user "
              "to the 'dialout' group). If the port opens but no data arrives, flash the firmware "
              "(firmware/README.md).",
    "nidaq": "Install the NI-DAQmx driver, check the device name in NI MAX against "
             "acquisition.nidaq.device, and the USB cable; or use --source serial.",
    "emulator": "The built-in emulator always connects: please report this as a bug, with the output "
                "of `robopatient monitor --source emulator --duration 3`.",
    "replay": "Give a readable `T<n> S<k>.txt` trace, or a folder of them, with --path.",
}
RATE_REMEDY = ("Plug the board straight into the PC or into a powered hub with a short, good USB cable; "
               "close programs that load the CPU; `robopatient monitor --duration 10` shows drops and "
               "errors live.")
CELL_REMEDY = ("Check the wiring of that load cell and its HX711 board (hardware/README.md): power, "
               "clock and data lines, and the connector.")
SATURATION_REMEDY = ("Take any load off the plate; if it stays saturated, the cell or its wiring is "
                     "faulty (hardware/README.md).")
CALIBRATION_REMEDY = ("Calibrate the plate: kiosk operator window -> Calibration (tare, known weights "
                      "per cell, save to the board); hardware/README.md describes the procedure.")
TOTAL_REMEDY = ("The board and this program disagree on the calibration or the arithmetic: reconnect the "
                "board (it re-reads the calibration), and flash the current firmware (firmware/README.md).")
FIRMWARE_REMEDY = ("Flash the firmware that comes with this program (hardware/README.md, Flashing); if the board "
                   "speaks a newer protocol than this program, install the matching program instead.")
POWER_REMEDY = "Power the board from a good USB port or powered hub; a watchdog reset means a firmware fault."
# DIAG reset_cause bits (MCUSR, firmware/PROTOCOL.md) that mean trouble.
RESET_BROWN_OUT, RESET_WATCHDOG = 0x04, 0x08


@dataclass
class BoardReading:
    """What the board check saw: the source's status after reading it for `duration_s`."""

    source: str  # source kind: serial, nidaq, emulator, replay
    status: SourceStatus | None
    samples: int = 0
    device_span_s: float = 0.0  # device time from the first to the last sample
    duration_s: float = 0.0
    framed: bool = False  # speaks the board protocol (INFO, DIAG); NI-DAQ and replay do not
    median_force_n: float = float("nan")
    error: str = ""  # the source could not be opened or started
    total_diff_n: float = float("nan")  # largest |board's own total - host's sum of the cells|


def read_board(config: Config, source_name: str, *, port: str | None = None,
               path: str | None = None, source=None) -> BoardReading:
    """Open (or take) a source, read it through the signal pipeline for `selftest.source_s`
    seconds, close it. `source`: an already created, not started source (tests pass an emulator
    with injected faults); default: `open_source(config, source_name, ...)`."""
    from robopatient.sources.framed import FramedSource

    duration = config.selftest.source_s
    try:
        if source is None:
            source = open_source(config, source_name, port=port, path=path)
        source.start()
    except (OSError, RobopatientError, RuntimeError) as exc:  # no board found, no driver, bad --path
        return BoardReading(source_name, None, error=str(exc))
    reading = BoardReading(source_name, None, framed=isinstance(source, FramedSource))
    forces: list[np.ndarray] = []
    first = last = None
    t0 = time.monotonic()
    try:
        pipeline = make_pipeline(config, source)
        while time.monotonic() - t0 < duration:
            raw = source.read(timeout=0.1)
            if raw is None or len(raw) == 0:
                continue
            reading.samples += len(raw)
            first = raw.t_device_s[0] if first is None else first
            last = raw.t_device_s[-1]
            forces.append(pipeline.process(raw).filtered_n)
            info = source.status().info
            if info and "offsets" in info:
                diff = total_discrepancy_n(raw, info["offsets"], info["scales"])
                reading.total_diff_n = np.nanmax([reading.total_diff_n, diff])
    finally:
        reading.duration_s = time.monotonic() - t0
        reading.status = source.status()
        source.close()
    if first is not None:
        reading.device_span_s = float(last - first)
        reading.median_force_n = float(np.median(np.concatenate(forces)))
    return reading


# The board rounds its total to 1 mN and scales in f32; the host sums in f64.
TOTAL_TOLERANCE_N = 0.005


def total_discrepancy_n(raw, offsets, scales) -> float:
    """Largest difference between the board's own total and the host's sum of the cells, each
    cell as the board computes it (PROTOCOL.md SAMPLE: (count - offset) / scale, FAULT cells left
    out), with the calibration the board reported in INFO. NaN when the board sent no totals."""
    board = np.asarray(raw.board_total_n, dtype=float)
    if not np.isfinite(board).any():
        return float("nan")
    cells = (np.asarray(raw.values, dtype=float) - np.asarray(offsets, float)) / np.asarray(scales, float)
    cells[(np.asarray(raw.status) & int(Status.FAULT)) != 0] = 0.0
    return float(np.nanmax(np.abs(cells.sum(axis=1) - board)))


def judge_link(r: BoardReading) -> CheckResult:
    name, remedy = "board link", LINK_REMEDY.get(r.source, LINK_REMEDY["serial"])
    s = r.status
    if r.error or s is None:
        return _fail(name, r.error or f"{r.source}: no status", remedy)
    if s.state != LinkState.CONNECTED:
        return _fail(name, f"{s.name}: not connected after {r.duration_s:.1f} s"
                     + (f" ({s.message})" if s.message else ""), remedy)
    if r.samples == 0 and s.board_protocol is not None:
        return _fail(name, s.message, FIRMWARE_REMEDY)
    if r.samples == 0:
        return _fail(name, f"{s.name}: connected, but no samples in {r.duration_s:.1f} s", remedy)
    about = ""
    if s.info:
        fw = ".".join(str(v) for v in s.info.get("fw_version", ()))
        about = f", firmware {fw}, protocol {s.info.get('protocol')}"
    return CheckResult(name, "PASS", f"{s.name}{about}; {r.samples} samples in {r.duration_s:.1f} s, "
                                     f"resting force {r.median_force_n:.2f} N")


def judge_rate(r: BoardReading, tolerance: float) -> CheckResult:
    name = "board rate"
    s = r.status
    if r.error or s is None or r.samples < 2 or r.device_span_s <= 0:
        return CheckResult(name, "SKIP", "no data (see board link)")
    rate = (r.samples - 1) / r.device_span_s
    configured = s.configured_rate_hz
    problems = []
    if configured > 0 and abs(rate / configured - 1.0) > tolerance:
        problems.append(f"{rate:.1f} Hz measured, {configured:.0f} Hz configured")
    for count, what in ((s.seq_gaps, "dropped frames (sequence gaps)"), (s.crc_errors, "CRC errors"),
                        (s.framing_errors, "framing errors"), (s.reconnects, "reconnects")):
        if count:
            problems.append(f"{count} {what}")
    if problems:
        return _fail(name, "; ".join(problems), RATE_REMEDY)
    return CheckResult(name, "PASS", f"{rate:.1f} Hz (configured {configured:.0f} Hz), no drops, "
                                     "no CRC or framing errors")


def judge_diagnostics(r: BoardReading) -> CheckResult:
    name = "board diagnostics"
    if r.error or r.status is None or r.status.state != LinkState.CONNECTED:
        return CheckResult(name, "SKIP", "no data (see board link)")
    s = r.status
    if not r.framed:
        return CheckResult(name, "SKIP", f"{s.name} has no board diagnostics")
    if s.diag is None:
        return _fail(name, f"no DIAG report in {r.duration_s:.1f} s",
                     "Flash the current firmware (firmware/README.md): it reports diagnostics every second.")
    d, problems, remedies = s.diag, [], []
    for ch in range(4):
        cell = f"cell {ch + 1}"
        if s.faults[ch] or d["rate_dhz"][ch] == 0:
            problems.append(f"{cell} not responding")
            remedies.append(CELL_REMEDY)
        elif d["fault"][ch]:
            problems.append(f"{cell} had {d['fault'][ch]} faults since the board started")
            remedies.append(CELL_REMEDY)
        if s.saturated[ch]:
            problems.append(f"{cell} saturated")
            remedies.append(SATURATION_REMEDY)
        if d["desync"][ch]:
            problems.append(f"{cell} out of step in {d['desync'][ch]} reads (its data line was low during "
                            "the gain pulses: a glitch on the clock line)")
            remedies.append(CELL_REMEDY)
    if r.total_diff_n > TOTAL_TOLERANCE_N:
        problems.append(f"the board's total differs from the sum of its cells by up to {r.total_diff_n:.3f} N")
        remedies.append(TOTAL_REMEDY)
    if d["rx_errors"] or d["uart_overruns"]:
        problems.append(f"{d['rx_errors']} corrupted commands, {d['uart_overruns']} UART overruns")
        remedies.append(RATE_REMEDY)
    cal = (s.info or {}).get("cal_status", CalStatus.LOADED)
    if cal != CalStatus.LOADED:
        problems.append(f"calibration {CalStatus(cal).name.lower()}: default scales in use")
        remedies.append(CALIBRATION_REMEDY)
    if d["reset_cause"] & (RESET_BROWN_OUT | RESET_WATCHDOG):
        problems.append("last reset by " + ("brown-out" if d["reset_cause"] & RESET_BROWN_OUT else "watchdog"))
        remedies.append(POWER_REMEDY)
    if problems:
        return _fail(name, "; ".join(problems), " ".join(dict.fromkeys(remedies)))
    rates = "/".join(f"{v / 10:.0f}" for v in d["rate_dhz"])
    total = "" if np.isnan(r.total_diff_n) else f", board total = sum of cells within {r.total_diff_n * 1e3:.1f} mN"
    return CheckResult(name, "PASS", f"4 cells responding ({rates} Hz), none saturated, calibration "
                                     f"loaded{total}, up {d['uptime_s']} s")


def check_board(config: Config, source_name: str, *, port: str | None = None,
                path: str | None = None, source=None) -> list[CheckResult]:
    r = read_board(config, source_name, port=port, path=path, source=source)
    return [judge_link(r), judge_rate(r, config.selftest.rate_tolerance), judge_diagnostics(r)]


# --------------------------------------------------------------------------- audio

AUDIO_DEVICE_REMEDY = ("Connect speakers or headphones and check that the system shows an output device; "
                       "choose one with audio.device (its index or part of its name, as listed); or run "
                       "silently with --audio none.")
AUDIO_LATENCY_REMEDY = ("Lower the output latency: audio.latency = \"low\" or seconds such as 0.01, "
                        "audio.blocksize = 256; on Windows choose a WASAPI or ASIO device in audio.device.")
AUDIO_CUES = 3


def check_audio(config: Config, backend: AudioBackend | None = None) -> CheckResult:
    """Open the player (renders every variant of the configured bank), play a short cue a few
    times and take the median trigger-to-output latency from the player's onset reports."""
    from robopatient.audio.bank import BankError
    from robopatient.audio.player import AudioDeviceError, open_player

    name, cfg = "audio output", config.selftest
    audio = dataclasses.replace(config.audio, backend=backend) if backend else config.audio
    try:
        player = open_player(audio)
    except AudioDeviceError as exc:
        return _fail(name, " ".join(ln.strip() for ln in str(exc).splitlines()), AUDIO_DEVICE_REMEDY)
    except (BankError, ConfigError, OSError) as exc:
        return _fail(name, str(exc), "Point audio.bank at a bank folder with a bank.toml (sounds/README.md), "
                                     "or leave it empty for the default voices.")
    try:
        tracks = sum(len(t) for t in player.bank.voices.values())
        variants = sum(g.size for g in player.grids.values())
        bank = (f"{variants} variants of the {tracks} tracks of {player.bank.name!r} ({player.bank.path}) "
                f"rendered in {player.render_s:.2f} s")
        latencies = []
        for _ in range(AUDIO_CUES):
            cue = player.play_cue("palpation_start")
            onset = cue.onset_monotonic(timeout=cfg.audio_timeout_s)
            if onset is None:
                return _fail(name, f"{player.backend}: the output stream did not play the cue within "
                                   f"{cfg.audio_timeout_s:.0f} s", AUDIO_DEVICE_REMEDY)
            latencies.append((onset - cue.t_trigger) * 1e3)
            time.sleep(cue.duration_s)  # let it play out: the operator hears it
        latency_ms = float(np.median(latencies))  # one late callback (a stalled machine) is not the device
        if player.backend == "none":
            return CheckResult(name, "PASS", f"backend none: silent, no output device checked; {bank}")
        device = getattr(player, "device_name", "?")
        detail = (f"{device}: cue reached the output {latency_ms:.1f} ms after the trigger (median of "
                  f"{AUDIO_CUES} cues; stream latency {player.latency_s * 1e3:.1f} ms); {bank}")
        if latency_ms > cfg.audio_latency_max_ms:
            return _fail(name, detail + f"; more than {cfg.audio_latency_max_ms:.0f} ms", AUDIO_LATENCY_REMEDY)
        return CheckResult(name, "PASS", detail)
    finally:
        player.close()


# --------------------------------------------------------------------------- display

DISPLAY_REMEDY = ("Run it in the desktop session that shows the kiosk (over SSH: DISPLAY=:0, or the "
                  "Wayland session's WAYLAND_DISPLAY); on Linux install the Qt libraries in "
                  "scripts/apt-packages.txt (libxcb-cursor0, libxkbcommon0, libegl1). For a headless "
                  "check only: --display offscreen.")
SCREEN_REMEDY = ("Connect and switch on the screen or projector, or set ui.participant_screen / "
                 "ui.operator_screen (0 = first screen, -1 = operator on the participant's screen).")


def _self_command() -> list[str]:
    """How to run this program again: the bundle's executable, or this Python with -m."""
    if getattr(sys, "frozen", False):
        return [sys.executable]
    return [sys.executable, "-m", "robopatient"]


def probe_display() -> int:
    """The child's side: create a window, render it, print platform and screens as JSON."""
    from PySide6.QtWidgets import QApplication, QLabel  # only here: the display check is Qt's

    # A widget needs a QApplication (instance() is typed as the QCoreApplication base).
    app = cast(QApplication, QApplication.instance() or QApplication(["robopatient-selftest"]))
    window = QLabel("Robopatient self-test")
    window.resize(320, 200)
    window.show()
    app.processEvents()
    image = window.grab().toImage()
    window.close()
    screens = [{"name": s.name(), "width": s.geometry().width(), "height": s.geometry().height()}
               for s in app.screens()]
    print(json.dumps({"platform": app.platformName(), "screens": screens, "blank": image.isNull()}))
    return 0


class DisplayProbe:
    """Starts the display probe in a child process now, judges it later (it runs meanwhile)."""

    def __init__(self, platform: str = "", timeout_s: float = 30.0):
        env = dict(os.environ)
        if platform:
            env["QT_QPA_PLATFORM"] = platform
        self.timeout_s = timeout_s
        self._t0 = time.monotonic()
        self._proc = subprocess.Popen(_self_command() + ["selftest", "--probe-display"], env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def result(self, ui: UIConfig) -> CheckResult:
        name = "display"
        remaining = max(0.1, self.timeout_s - (time.monotonic() - self._t0))
        try:
            out, err = self._proc.communicate(timeout=remaining)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.communicate()
            return _fail(name, f"Qt did not open a window within {self.timeout_s:.0f} s", DISPLAY_REMEDY)
        if self._proc.returncode != 0:
            return _fail(name, f"Qt cannot open a window (exit {self._proc.returncode}): {_qt_reason(err)}",
                         DISPLAY_REMEDY)
        try:
            probe = json.loads(out.strip().splitlines()[-1])
        except (json.JSONDecodeError, IndexError):
            return _fail(name, f"the display probe printed no result: {_qt_reason(err)}", DISPLAY_REMEDY)
        return judge_display(probe, ui)


def _qt_reason(stderr: str) -> str:
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    for ln in lines:  # Qt's own diagnosis, when it gives one
        if "platform plugin" in ln or "could not connect to display" in ln.lower():
            return ln
    return lines[-1] if lines else "no message"


def judge_display(probe: dict, ui: UIConfig) -> CheckResult:
    name = "display"
    screens, platform = probe.get("screens", []), probe.get("platform", "?")
    if probe.get("blank") or not screens:
        return _fail(name, f"Qt platform {platform}: no screen, or the test window did not render",
                     DISPLAY_REMEDY)
    missing = []
    if not 0 <= ui.participant_screen < len(screens):
        missing.append(f"ui.participant_screen = {ui.participant_screen}")
    if not -1 <= ui.operator_screen < len(screens):  # -1: on the participant's screen
        missing.append(f"ui.operator_screen = {ui.operator_screen}")
    listing = ", ".join(f"{s['name'] or f'screen {i}'} {s['width']}x{s['height']}" for i, s in enumerate(screens))
    if missing:
        return _fail(name, f"{len(screens)} screen(s) ({listing}) but {' and '.join(missing)}", SCREEN_REMEDY)
    note = "; headless: no physical screen checked" if platform in ("offscreen", "minimal") else ""
    return CheckResult(name, "PASS", f"Qt {platform}: window rendered; screens: {listing}{note}")


# --------------------------------------------------------------------------- data folder


def check_data_folder(folder: str | Path, min_free_mb: float) -> CheckResult:
    """The session data folder (or, if it does not exist yet, the folder it will be created in)
    takes a synced file and has free space. Leaves nothing behind."""
    name = "data folder"
    path = Path(folder).expanduser().absolute()
    remedy = f"Choose a folder this user can write: session.data_dir in the config, or --data-dir (now {path})."
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir():
        return _fail(name, f"{path}: {existing} is a file, not a folder", remedy)
    probe = existing / f".robopatient-selftest-{os.getpid()}.tmp"
    payload = os.urandom(64 * 1024)
    try:
        with open(probe, "xb") as f:  # what the session logs do: write, then fsync
            f.write(payload)
            f.flush()
            os.fsync(f.fileno())
        ok = probe.read_bytes() == payload
    except OSError as exc:
        return _fail(name, f"{path}: cannot write in {existing} ({exc.strerror or exc})", remedy)
    finally:
        probe.unlink(missing_ok=True)
    if not ok:
        return _fail(name, f"{existing}: a written file read back different", "The disk is failing: use another one.")
    free_mb = shutil.disk_usage(existing).free / 1e6
    if free_mb < min_free_mb:
        return _fail(name, f"{path}: {free_mb:.0f} MB free, {min_free_mb:.0f} MB needed",
                     "Free disk space, or move session.data_dir to a larger disk.")
    created = "" if existing == path else " (will be created)"
    return CheckResult(name, "PASS", f"{path}{created}: writable, {free_mb / 1000:.1f} GB free")


# --------------------------------------------------------------------------- session


SESSION_REMEDY = ("Fix the [session] and [learning] settings named above in the config; if the config is "
                  "the default one, report this as a bug with the output of `robopatient session run "
                  "--autopilot parametric --fast --out DIR`.")


def short_session_config(config: Config) -> Config:
    """The config for the self-test's session: the first voice only, no familiarisation, a few
    trials; everything else (protocol timings, agent, audio bank) as configured."""
    n = config.selftest.session_trials
    session = dataclasses.replace(config.session, voices=config.session.voices[:1],
                                  familiarisation_trials=0, trials_per_voice=n)
    return dataclasses.replace(config, session=session)


def check_session(config: Config) -> CheckResult:
    """A short autopilot session, headless, through the session engine on a virtual clock, with
    the emulator and the silent audio backend; then the log is read back and checked."""
    from robopatient.audio.player import open_player
    from robopatient.clock import VirtualClock
    from robopatient.session.autopilot import Autopilot, load_participants
    from robopatient.session.create import new_session

    name, timeout = "session", config.selftest.session_timeout_s
    short = short_session_config(config)
    voice = short.session.voices[0] if short.session.voices else ""
    clock = VirtualClock()
    source = open_source(short, "emulator", clock=clock)
    source.start()
    tmp = Path(tempfile.mkdtemp(prefix="robopatient-selftest-"))
    player = engine = runner = None
    t0 = time.perf_counter()
    try:
        try:
            player = open_player(dataclasses.replace(short.audio, backend="none"))
            engine = new_session(short, source, "selftest", data_dir=tmp, player=player, clock=clock,
                                 voices=[voice])
            autopilot = Autopilot(engine, source, load_participants([f"parametric:{voice}"]))
        except (RobopatientError, OSError) as exc:
            return _fail(name, f"cannot start a session: {exc}", SESSION_REMEDY)
        # A daemon thread, so that a session that never ends cannot hang the self-test.
        errors: list[BaseException] = []
        runner = threading.Thread(target=_run_virtual, args=(engine, autopilot, errors), daemon=True)
        runner.start()
        runner.join(timeout)
        if runner.is_alive():
            engine.abort()
            runner.join(5.0)
            return _fail(name, f"the {short.session.trials_per_voice}-trial session did not finish within "
                               f"{timeout:.0f} s", SESSION_REMEDY)
        if errors:
            return _fail(name, f"the session engine failed: {type(errors[0]).__name__}: {errors[0]}",
                         SESSION_REMEDY)
        return judge_session_log(engine, short, time.perf_counter() - t0)
    finally:
        if engine is not None:
            engine.close()
        if player is not None:
            player.close()
        source.close()
        if runner is None or not runner.is_alive():  # never pull the folder from under a live run
            shutil.rmtree(tmp, ignore_errors=True)


def judge_session_log(engine, config: Config, elapsed_s: float) -> CheckResult:
    """The ended session's snapshot and its folder, read back with the session's own reader."""
    from robopatient.session import logs

    name, n = "session", config.session.trials_per_voice
    snap = engine.snapshot()
    if snap.error or snap.aborted:
        return _fail(name, f"the session ended with an error: {snap.error or 'aborted'}", SESSION_REMEDY)
    try:
        folder = Path(engine.folder)
        meta = logs.read_meta(folder)
        rows = logs.read_trials(folder).rows
        left = logs.check_rows(folder, rows, meta["plan"])
    except (RobopatientError, OSError, KeyError) as exc:  # SessionLogError among them
        return _fail(name, f"the session log does not read back: {exc}", SESSION_REMEDY)
    valid = [r for r in rows if r["valid"] == "1"]
    if left is not None or len(valid) != n:
        return _fail(name, f"{len(valid)} of {n} trials in the log", SESSION_REMEDY)
    answers = collections.Counter(Answer.parse(r["answer"]) for r in valid)
    return CheckResult(name, "PASS", (
        f"{n} autopilot trials ({config.session.voices[0]} voice, agent {config.learning.agent}, emulator, "
        f"silent) in {elapsed_s:.1f} s; answers: " + ", ".join(f"{k} {v}" for k, v in sorted(answers.items()))
        + f"; log and {sum(int(r['n_samples']) for r in valid)} samples read back"))


def _run_virtual(engine, autopilot, errors: list[BaseException]) -> None:
    try:
        engine.run_virtual(autopilot)
    except Exception as exc:  # reported in the table, not as a traceback
        errors.append(exc)


# --------------------------------------------------------------------------- table and command


# --------------------------------------------------------------------------- teaching


TEACHING_REMEDY = ("Fix the file or key named above: teaching cases are TOML files (robopatient teach cases "
                   "lists the shipped ones), voice profiles are written by `robopatient teach profile`; "
                   "teaching.profiles maps a voice to its profile file.")


def check_teaching(config: Config, mode: str) -> CheckResult:
    """Teaching mode: every shipped case loads, the configured case resolves, and the voice profile
    of the configured voice resolves against the sound bank (one sound per pain level)."""
    name = "teaching"
    if mode != "teach":
        return CheckResult(name, "SKIP", "study mode (kiosk.mode); --mode teach checks the cases and the voice "
                                         "profile")
    from robopatient.audio.player import open_player
    from robopatient.teaching.cases import resolve_case, shipped_cases
    from robopatient.teaching.engine import exam_voice
    from robopatient.teaching.voice_profile import profile_for
    t = config.teaching
    try:
        cases = shipped_cases()
        case = resolve_case(t.case)
    except (RobopatientError, OSError) as exc:
        return _fail(name, f"cases: {exc}", TEACHING_REMEDY)
    try:
        player = open_player(dataclasses.replace(config.audio, backend="none"))
    except (RobopatientError, OSError) as exc:
        return _fail(name, f"sound bank: {exc}", TEACHING_REMEDY)
    try:
        profile = profile_for(exam_voice(config, player), t.profiles)
        sounds = profile.level_sounds(player.bank, t.levels)
    except (RobopatientError, OSError, KeyError) as exc:
        return _fail(name, f"voice profile: {exc}", TEACHING_REMEDY)
    finally:
        player.close()
    return CheckResult(name, "PASS", f"{len(cases)} cases ({', '.join(cases)}); case {case.name!r}; voice "
                                     f"{t.voice!r} profile {profile.source or 'preset'}: "
                                     f"{len(sounds)} pain-level sounds")


BUG_REMEDY = "An unexpected error in the program: please report it with the whole output of this command."


def guarded(names: list[str], check, *args, **kwargs) -> list[CheckResult]:
    """Run one check; an unexpected exception becomes a FAIL of its rows, so that one broken
    part (e.g. a library missing from a bundle) never hides the results of the others."""
    try:
        out = check(*args, **kwargs)
    except Exception as exc:  # any error is a finding of the self-test, reported in its row
        where = traceback.extract_tb(exc.__traceback__)[-1]
        detail = f"unexpected {type(exc).__name__}: {exc} (at {Path(where.filename).name}:{where.lineno})"
        return [_fail(n, detail, BUG_REMEDY) for n in names]
    return out if isinstance(out, list) else [out]
