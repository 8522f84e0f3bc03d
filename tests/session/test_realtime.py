"""On the emulator in real time: the sound is triggered on the very frame that crosses the
target (device timeline), from the acquisition thread, and the logged onset follows within the
audio path's latency (silent backend: it keeps a 256-frame stream's timing)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robopatient.audio.player import open_player
from robopatient.clock import RealClock
from robopatient.records.samples import read_samples
from robopatient.session import logs
from robopatient.session.autopilot import Autopilot, load_participants
from robopatient.session.create import new_session
from robopatient.sources import open_source


@pytest.mark.realtime
def test_trigger_on_the_crossing_frame_and_onset_within_the_audio_latency(tmp_path, helpers):
    config = helpers.short_config(voices=["male"], familiarisation_trials=0, trials_per_voice=4,
                                  break_after_trial=0, ready_s=0.3, palpation_s=1.6, decision_s=0.6)
    config = dataclasses.replace(
        config, signal=dataclasses.replace(config.signal, tare_s=0.3),
        session=dataclasses.replace(config.session, autopilot=dataclasses.replace(
            config.session.autopilot, onset_median_s=0.35, onset_log_sd=0.1, answer_median_s=0.2)))
    clock = RealClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    player = open_player(dataclasses.replace(config.audio, backend="none"))
    try:
        engine = new_session(config, source, "P1", data_dir=tmp_path, player=player, clock=clock)
        pilot = Autopilot(engine, source, load_participants(["parametric"]))
        engine.start()
        pilot.start()
        assert engine.wait(60.0), f"the session did not end: {engine.snapshot().state}"
        pilot.stop()
        engine.close()
    finally:
        source.close()
        player.close()
    rows = logs.read_trials(engine.folder).rows
    assert len(rows) == 4 and all(r["valid"] == "1" for r in rows)
    report = []
    for r in rows:
        s = read_samples(engine.folder / r["samples"])
        window = np.flatnonzero(np.isin(s["phase"], ("palpate", "trigger")))
        f = s["filtered_n"][window]
        k = int(np.flatnonzero(f >= float(r["target_n"]))[0])
        assert k > 0 and f[k - 1] < float(r["target_n"])  # the frame before was below the target
        assert int(s["seq"][window[k]]) == int(r["trigger_frame"])  # the very crossing frame
        assert s["t_device_s"][window[k]] == float(r["t_trigger_device_s"])
        arrival, call, onset = float(r["t_trigger_host_s"]), float(r["t_sound_call_s"]), float(r["onset_s"])
        assert 0.0 <= call - arrival < 0.25  # generous: this machine stalls up to ~200 ms
        assert 0.0 <= onset - call <= 2 * player.latency_s + 0.005
        report.append(f"frame {r['trigger_frame']}: call +{(call - arrival) * 1e3:.2f} ms after arrival, "
                      f"onset +{(onset - call) * 1e3:.2f} ms after the call")
    print("\nreal-time trigger check (emulator 80 Hz, silent 256-frame backend, latency "
          f"{player.latency_s * 1e3:.2f} ms):\n  " + "\n  ".join(report))
