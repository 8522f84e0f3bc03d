"""LSL outlets on the loopback interface, read back by an inlet in the test: a teaching exam on the
emulator (virtual clock) and a short study session; the sound markers against the sound calls."""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np
import pytest

pylsl = pytest.importorskip("pylsl")  # a runtime dependency: present wherever the package is installed

from robopatient.audio.player import open_player  # noqa: E402
from robopatient.clock import VirtualClock  # noqa: E402
from robopatient.config import config_from_dict  # noqa: E402
from robopatient.records import lsl  # noqa: E402
from robopatient.records.samples import read_samples  # noqa: E402
from robopatient.sources import open_source  # noqa: E402
from robopatient.teaching.abdomen import AbdomenMap  # noqa: E402
from robopatient.teaching.cases import resolve_case  # noqa: E402
from robopatient.teaching.create import new_exam  # noqa: E402
from robopatient.teaching.scripted_trainee import make_trainee  # noqa: E402


def _inlet(name: str, source_id: str):
    found = pylsl.resolve_bypred(f"name='{name}' and source_id='{source_id}'", 1, 10.0)
    assert found, f"{name} not found on this machine"
    inlet = pylsl.StreamInlet(found[0], max_buflen=3600, processing_flags=0)
    inlet.open_stream(10.0)
    return inlet


def _drain(inlet, quiet_s: float = 1.0):
    samples, stamps = [], []
    while True:
        chunk, ts = inlet.pull_chunk(timeout=quiet_s, max_samples=100_000)
        if not ts:
            return samples, np.array(stamps)
        samples += chunk
        stamps += ts


@pytest.mark.slow
def test_a_teaching_exam_streams_force_and_markers(tmp_path):
    source_id = f"rp-test-{os.getpid()}"
    config = config_from_dict({"records": {"lsl": {"enabled": True, "source_id": source_id}}})
    case = resolve_case("cholecystitis")  # the systematic trainee's brief deep press there hurts: several sounds
    trainee = make_trainee("systematic", case, AbdomenMap.from_config(config.teaching.abdomen), 0)
    clock = VirtualClock()
    player = open_player(config_from_dict({"audio": {"backend": "none"}}).audio)
    calls: list[float] = []
    real_trigger = player.trigger

    def trigger(variant):
        calls.append(pylsl.local_clock())
        return real_trigger(variant)
    player.trigger = trigger
    source = open_source(config, "emulator", clock=clock)
    source.start()
    try:
        streams = lsl.open_streams(config, source, "teach", virtual=True)
        assert streams is not None
        force_in = _inlet(lsl.FORCE_NAME, source_id + "-force")
        marker_in = _inlet(lsl.MARKER_NAME, source_id + "-markers")
        info = force_in.info()
        ch = info.desc().child("channels").child("channel")
        labels, units = [], []
        while not ch.empty():
            labels.append(ch.child_value("label"))
            units.append(ch.child_value("unit"))
            ch = ch.next_sibling()
        assert labels == [c[0] for c in lsl.CHANNELS] and units == ["N"] * 5 + ["mm"] * 2
        assert info.nominal_srate() == pytest.approx(source.status().configured_rate_hz)
        engine = new_exam(config, source, case, player=player, data_dir=tmp_path, clock=clock,
                          pipeline=lsl.tapped_pipeline(config, source, streams))
        engine.add_listener(lsl.exam_listener(streams, engine.sounds))
        engine.run_virtual(trainee)
        engine.close()
        samples, ts = _drain(force_in)
        markers, mts = _drain(marker_in)
    finally:
        source.close()
        player.close()

    # Force: every sample the exam logged, with its values, at its device time mapped to LSL time.
    logged = read_samples(engine.folder / "samples.csv")
    data = np.array(samples)
    t_dev = ts - streams.clock.offset
    idx = np.searchsorted(t_dev, logged["t_device_s"] - 1e-6)
    assert len(logged["t_device_s"]) > 1000 and idx.max() < len(t_dev)
    assert np.allclose(t_dev[idx], logged["t_device_s"], atol=1e-5)
    assert np.allclose(data[idx, 0], logged["filtered_n"], atol=0.01)
    assert np.allclose(data[idx, 1], logged["cell1_n"], atol=0.01)
    assert np.all(np.diff(ts) > 0) and np.allclose(np.diff(ts)[:50], 1 / info.nominal_srate(), rtol=0.05)

    # Markers: one "sound" per sound call, with its variant, a few milliseconds after the call.
    events = [json.loads(m[0]) for m in markers]
    sounds = [(e, t) for e, t in zip(events, mts) if e["event"] == "sound"]
    assert len(sounds) == len(calls) == len(engine.pain_events) >= 3
    for (e, _), pain in zip(sounds, engine.pain_events):
        assert e["level"] == pain["level"] and e["variant"] == list(engine.sounds[pain["level"]])
    offsets_ms = [(t - c) * 1000 for (_, t), c in zip(sounds, calls)]
    print(f"LSL marker - sound call: median {statistics.median(offsets_ms):.3f} ms, worst {max(offsets_ms):.3f} ms "
          f"over {len(offsets_ms)} sounds")
    assert min(offsets_ms) >= 0 and statistics.median(offsets_ms) < 2.0 and max(offsets_ms) < 50.0
    answers = [e for e in events if e["event"] == "answer"]
    assert answers and answers[-1]["region"] == engine.debrief.answer["named"]
    assert {"teach"} == {e["app"] for e in events} and any(e["event"] == "state" for e in events)


@pytest.mark.slow
def test_a_study_session_marks_crossings_sounds_and_answers(tmp_path):
    source_id = f"rp-study-{os.getpid()}"
    config = tmp_path / "c.toml"
    config.write_text('[session]\nvoices = ["male"]\nfamiliarisation_trials = 0\ntrials_per_voice = 3\n'
                      'break_after_trial = 0\n[learning]\nagent = "interactive"\n'
                      f'[records.lsl]\nenabled = true\nsource_id = "{source_id}"\n')
    # The session runs in a child process (as `session run` does); the inlet here must be open first,
    # so the child waits until this process has found both streams (a file says so).
    ready = tmp_path / "inlets-open"
    child = subprocess.Popen([sys.executable, "-c", f"""
import os, sys, time
os.environ["LSLAPICFG"] = {os.environ["LSLAPICFG"]!r}
from robopatient.records import lsl
real = lsl.open_streams
def wait_for_inlets(*a, **k):
    s = real(*a, **k)
    deadline = time.monotonic() + 60
    while not os.path.exists({str(ready)!r}) and time.monotonic() < deadline:
        time.sleep(0.05)
    return s
lsl.open_streams = wait_for_inlets
from robopatient.cli import main
sys.exit(main(["session", "run", "--config", {str(config)!r}, "--autopilot", "parametric", "--participant", "P1",
               "--fast", "--quiet", "--out", {str(tmp_path / "out")!r}]))
"""], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        marker_in = _inlet(lsl.MARKER_NAME, source_id + "-markers")
        force_in = _inlet(lsl.FORCE_NAME, source_id + "-force")
        ready.touch()
        markers, mts, samples = [], [], []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            running = child.poll() is None
            m, t = _drain(marker_in, quiet_s=0.2)
            markers, mts, samples = markers + m, [*mts, *t], samples + _drain(force_in, quiet_s=0.05)[0]
            if not running:
                break
        out, err = child.communicate(timeout=10)
    finally:
        child.kill()
    assert child.returncode == 0, err
    events = [json.loads(m[0]) for m in markers]
    kinds = [e["event"] for e in events]
    assert kinds.count("sound") == kinds.count("crossing") >= 1
    crossings = [(e, t) for e, t in zip(events, mts) if e["event"] == "crossing"]
    sounds = [(e, t) for e, t in zip(events, mts) if e["event"] == "sound"]
    for (c, tc), (s, _) in zip(crossings, sounds):
        assert c["seq"] == s["seq"] and c["force_n"] == s["force_n"] and s["amplitude"] > 0
    assert kinds.count("trial") == 3 and "answer" in kinds and {"study"} == {e["app"] for e in events}
    assert len(samples) > 100


def test_the_clock_map_takes_the_least_delayed_block():
    cm = lsl.ClockMap()
    rng = np.random.default_rng(0)
    true_offset = 1000.0
    for i in range(200):
        t_dev = i * 0.0125
        delay = 0.0005 + rng.exponential(0.003)
        cm.update(true_offset + t_dev + delay, t_dev)
    assert true_offset < cm.offset < true_offset + 0.0015
    cm.update(true_offset + 5.0 + 0.001, 0.0)  # the board restarted its clock: a new estimate at once
    assert cm.offset == pytest.approx(true_offset + 5.001)
    fixed = lsl.ClockMap(fixed=True)
    fixed.update(10.0, 0.0)
    fixed.update(10.5, 100.0)  # a virtual clock runs ahead of real time: the first offset stays
    assert fixed.offset == 10.0


@pytest.mark.realtime
def test_bench_ingest_measures_the_outlets_side_by_side():
    from robopatient.sources.cli_bench import _lsl_side_by_side

    r = _lsl_side_by_side(1.0)
    for name in ("80hz", "1khz"):
        assert 0 < r[f"cpu_fraction_{name}_no_lsl"] < 2 and 0 < r[f"cpu_fraction_{name}_lsl"] < 2
        cost = r[f"cpu_fraction_{name}_lsl"] - r[f"cpu_fraction_{name}_no_lsl"]
        assert r[f"cpu_lsl_cost_{name}"] == pytest.approx(cost, abs=1e-4)


def test_marker_payloads_are_json_at_any_depth():
    payload = lsl._plain({"a": float("nan"), "b": [np.float32(1.5), {"c": float("inf")}], "d": np.int64(3),
                          "e": (1, "x"), "f": object})
    assert payload == {"a": None, "b": [1.5, {"c": None}], "d": 3, "e": [1, "x"], "f": str(object)}


def test_a_failing_outlet_never_reaches_the_engine():
    streams = lsl.LslStreams(lsl.LslConfig(enabled=True, source_id=f"rp-fail-{os.getpid()}"), "study")

    class Broken:
        def push_sample(self, *a):
            raise RuntimeError("liblsl refused")
    streams.markers = Broken()
    lsl.session_listener(streams)(type("Ev", (), {"kind": "answer", "data": {"seq": 1}})())
    assert list(streams.errors) == ["marker: RuntimeError('liblsl refused')"]
