"""The study kiosk with [records.lsl]: its session's force and markers reach an inlet on this machine
(liblsl kept on the loopback interface, as in tests/records)."""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path

from robopatient.records import lsl

if "LSLAPICFG" not in os.environ:  # before pylsl is first loaded: discovery and data on loopback only
    _cfg = Path(tempfile.mkdtemp(prefix="lsl-")) / "lsl_api.cfg"
    _cfg.write_text(lsl.LOOPBACK_CFG)
    os.environ["LSLAPICFG"] = str(_cfg)

import pylsl  # noqa: E402

from robopatient.clock import VirtualClock  # noqa: E402
from robopatient.config import Config, LslConfig  # noqa: E402
from robopatient.sources import open_source  # noqa: E402
from robopatient.ui.study.controller import KioskController  # noqa: E402


def test_the_study_kiosk_streams_markers_and_force(qtbot, tmp_path):
    from robopatient.audio import open_player
    from robopatient.session.autopilot import Autopilot, load_participants

    cfg = Config()
    source_id = f"rp-kiosk-{os.getpid()}"
    config = dataclasses.replace(
        cfg, audio=dataclasses.replace(cfg.audio, backend="none"),
        session=dataclasses.replace(cfg.session, voices=["male"], familiarisation_trials=0, trials_per_voice=6,
                                    block_size=3, break_after_trial=0),
        records=dataclasses.replace(cfg.records, lsl=LslConfig(enabled=True, source_id=source_id)))
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    player = open_player(config.audio)
    participants = load_participants(["parametric"])
    c = KioskController(config, source, player, clock=clock, data_dir=tmp_path, kiosk=True, speed=0.0,
                        autopilot_factory=lambda engine: Autopilot(engine, source, participants))
    try:
        c.show(windowed=True)
        assert c.start_session("P1") and c.streams is not None
        found = pylsl.resolve_bypred(f"source_id='{source_id}-markers'", 1, 10.0)
        inlet = pylsl.StreamInlet(found[0], max_buflen=600)
        inlet.open_stream(10.0)
        force = pylsl.StreamInlet(pylsl.resolve_bypred(f"source_id='{source_id}-force'", 1, 10.0)[0])
        force.open_stream(10.0)
        engine = c.engine
        for _ in range(200_000):  # the engine stepped by the test (speed 0), as the pacer would
            if not engine.step():
                break
            clock.advance(config.session.virtual_step_s)
        markers, _ = inlet.pull_chunk(timeout=2.0, max_samples=10_000)
        samples, _ = force.pull_chunk(timeout=2.0, max_samples=100_000)
    finally:
        c.dispose()
        source.close()
        player.close()
    events = [json.loads(m[0]) for m in markers]
    kinds = [e["event"] for e in events]
    assert kinds.count("sound") == kinds.count("crossing") >= 1 and kinds.count("trial") == 6, kinds
    assert {e["app"] for e in events} == {"study"} and len(samples) > 100


def test_between_exams_the_teaching_kiosk_still_streams_the_force(qtbot, tmp_path):
    from robopatient.audio import open_player
    from robopatient.ui.teach.controller import TeachController

    cfg = Config()
    source_id = f"rp-idle-{os.getpid()}"
    config = dataclasses.replace(cfg, audio=dataclasses.replace(cfg.audio, backend="none"),
                                 records=dataclasses.replace(cfg.records, lsl=LslConfig(enabled=True,
                                                                                        source_id=source_id)))
    source = open_source(config, "emulator")  # the real clock: the idle reader runs
    source.start()
    player = open_player(config.audio)
    c = TeachController(config, source, player, data_dir=tmp_path, kiosk=True)
    try:
        force = pylsl.StreamInlet(pylsl.resolve_bypred(f"source_id='{source_id}-force'", 1, 10.0)[0])
        force.open_stream(10.0)
        c.show(windowed=True)
        assert c.engine is None and c.idle is not None
        got: list = []
        qtbot.waitUntil(lambda: got.extend(force.pull_chunk(timeout=0.2)[0]) or len(got) > 40, timeout=20_000)
    finally:
        c.dispose()
        source.close()
        player.close()
