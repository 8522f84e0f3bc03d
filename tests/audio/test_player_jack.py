"""The real player on a real PortAudio stream (JACK dummy driver), recorded through a loopback."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from robopatient.audio import AudioDeviceError, open_player
from robopatient.audio.loopback import first_sound, leading_zeros
from robopatient.audio.mixer import VOICE, Mixer

pytestmark = pytest.mark.jack


def _wait_frames(player, frame: int, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while player.frames_output < frame:
        assert time.monotonic() < deadline, "the output stream stopped advancing"
        time.sleep(0.0005)


def _record_freewheeling(recorder, player, play) -> tuple[np.ndarray, int]:
    """Run `play()` with JACK freewheeling (no real-time pacing, no xruns); returns the
    recording and the offset recorder frame - player frame."""
    recorder.connect()
    time.sleep(0.1)
    recorder.start()
    recorder.freewheel(True)
    try:
        first = play()
    finally:
        recorder.freewheel(False)
    rec = recorder.stop()
    frame, ref = first
    start = first_sound(rec)
    assert start is not None, "nothing was recorded through the loopback"
    return rec, start - leading_zeros(ref) - frame


@pytest.mark.parametrize("mode", ["resample", "preserve-duration", "preserve-formants"])
def test_every_variant_plays_as_rendered(jack_server, recorder, default_bank, jack_config, mode):
    jack_config = dataclasses.replace(jack_config, pitch_mode=mode)
    played = []
    with open_player(jack_config, default_bank) as player:
        def play():
            for voice in player.voices:
                player.set_voice(voice)
                for vid in range(player.grid.size):
                    tr = player.trigger(vid)
                    assert tr.onset_monotonic(10.0) is not None
                    ref = player.variant(vid)
                    played.append((voice, player.key(vid), tr.onset_frame, ref))
                    _wait_frames(player, tr.onset_frame + len(ref) + 512)
            return played[0][2], played[0][3]

        rec, offset = _record_freewheeling(recorder, player, play)
    assert len(played) == 192  # 2 voices x 6 tracks (3 study, 3 graded) x 4 amplitudes x 4 pitches
    full_level_rms = {}
    for voice, key, frame, ref in played:
        start = frame + offset
        seg = rec[start:start + len(ref)]
        assert len(seg) == len(ref), f"{voice} {key}: recording too short"
        assert not rec[start - 64:start].any(), f"{voice} {key}: sound before its onset frame"
        corr = np.corrcoef(seg, ref)[0, 1]
        assert corr > 0.99, f"{voice} {key}: correlation {corr:.4f}"
        gain = float(np.dot(seg, ref) / np.dot(ref, ref))
        assert abs(gain - 1.0) < 0.01, f"{voice} {key}: played at {gain:.4f} x the rendered level"
        rms = float(np.sqrt(np.mean(seg.astype(np.float64) ** 2)))
        if key.amplitude == 1.0:
            full_level_rms[(voice, key.track, key.pitch)] = rms
        else:  # the expected level: amplitude x the amplitude-1 variant, as recorded
            expected = key.amplitude * full_level_rms[(voice, key.track, key.pitch)]
            assert rms == pytest.approx(expected, rel=0.01), f"{voice} {key}"


def _max_jump(x: np.ndarray) -> float:
    return float(np.max(np.abs(np.diff(x.astype(np.float64)))))


@pytest.mark.parametrize("retrigger", ["cut", "mix"])
def test_retrigger_during_a_sound(jack_server, recorder, default_bank, jack_config, retrigger):
    jack_config = dataclasses.replace(jack_config, retrigger=retrigger)
    with open_player(jack_config, default_bank) as player:
        a_id, b_id = player.variant_id(0, 0, 0), player.variant_id(2, 0, 3)
        a, b = player.variant(a_id), player.variant(b_id)  # a long moan, then a short cry
        fade = int(round(jack_config.fade_ms * 1e-3 * player.samplerate))
        for _attempt in range(5):  # freewheeling runs fast: retry if b missed a's middle
            shots = []

            def play():
                ta = player.trigger(a_id)
                ta.onset_monotonic(10.0)
                _wait_frames(player, ta.onset_frame + 2048)
                tb = player.trigger(b_id)
                tb.onset_monotonic(10.0)
                _wait_frames(player, ta.onset_frame + len(a) + len(b) + 1024)
                shots.extend([ta.onset_frame, tb.onset_frame])
                return ta.onset_frame, a

            rec, offset = _record_freewheeling(recorder, player, play)
            d = shots[1] - shots[0]
            if 256 <= d <= len(a) - len(b):
                break
        else:
            pytest.fail("the second trigger never landed while the first sound played")
    start = shots[0] + offset
    out = rec[start:start + d + len(a) + len(b)]

    # What the documented behaviour produces: the same mixer, offline, with the same schedule.
    mixer = Mixer(fade)
    expected = np.zeros(len(out), np.float32)
    mixer.start(a, VOICE, cut=False)
    mixer.render(expected[:d])
    mixer.start(b, VOICE, cut=retrigger == "cut")
    mixer.render(expected[d:])
    assert np.corrcoef(out, expected)[0, 1] > 0.99
    assert np.max(np.abs(out - expected)) < 1e-4
    assert np.array_equal(out[:d], a[:d])

    after = out[d + fade:d + len(b)]
    if retrigger == "cut":  # after the fade only the new sound is left
        assert np.max(np.abs(after - b[fade:])) < 1e-6
    else:  # both go on: what is left after removing b is the rest of a
        rest = after - b[fade:]
        assert np.corrcoef(rest, a[d + fade:d + len(b)])[0, 1] > 0.99
    # No click: around the retrigger no sample-to-sample step exceeds what the sounds
    # themselves contain (plus the fade's own slope); a hard cut would jump by |a[d]|.
    bound = _max_jump(a) + _max_jump(b) + 0.01
    assert _max_jump(out[d - 256:d + fade + 256]) <= bound
    assert np.max(np.abs(out)) < 1.0


def test_triggers_from_another_thread_and_latency(jack_server, recorder, default_bank, jack_config):
    """The acquisition thread triggers; onsets are measured through the loopback in real time.
    Bounds are generous (this machine stalls); `robopatient bench audio` gives the numbers."""
    with open_player(jack_config, default_bank) as player:
        recorder.connect()
        time.sleep(0.2)
        recorder.start()
        vid = player.variant_id(2, 0, 3)
        shots = []

        def acquisition():
            for i in range(12):
                time.sleep(0.04 + 0.005 * i)
                tr = player.trigger(vid)
                shots.append((tr.t_trigger, tr.onset_monotonic(2.0)))
                time.sleep(0.03)
                player.stop()
                time.sleep(0.02)

        worker = threading.Thread(target=acquisition)
        worker.start()
        worker.join(30)
        time.sleep(0.05)
        rec = recorder.stop()
        ref = player.variant(vid)
    assert len(shots) == 12 and all(onset is not None for _, onset in shots)
    starts = recorder.cycle_start[:recorder.frames // recorder.blocksize]
    latencies, reported = [], []
    for t_trigger, onset in shots:
        block = max(0, int(np.searchsorted(starts, t_trigger)) - 2)
        found = first_sound(rec, block * recorder.blocksize)
        assert found is not None
        at = found - leading_zeros(ref)
        loop = recorder.time_of(at)
        latencies.append(loop - t_trigger)
        reported.append(onset - loop)
    assert np.median(latencies) < 0.030
    assert min(latencies) > -0.006  # never before the trigger's cycle
    # The logged onset is the loopback time plus the driver's output latency (2 periods here).
    assert 0.0 <= np.median(reported) < 0.030
    assert all(onset > t for t, onset in shots)


def test_unknown_device_lists_the_devices(jack_server, default_bank, jack_config):
    jack_config = dataclasses.replace(jack_config, device="no-such-card")
    with pytest.raises(AudioDeviceError) as err:
        open_player(jack_config, default_bank)
    message = str(err.value)
    assert "'no-such-card' not found" in message
    assert "system [JACK Audio Connection Kit]" in message  # the device that does exist
    assert "none" in message


def test_no_output_device_at_all_is_a_clear_error(tmp_path):
    """PortAudio with no JACK server and no sound card: a clear error, not a crash."""
    code = (
        "import sounddevice as sd\n"
        "if any(d['max_output_channels'] for d in sd.query_devices()): print('HAS-DEVICES')\n"
        "else:\n"
        "    from robopatient.audio import open_player, AudioDeviceError\n"
        "    try: open_player()\n"
        "    except AudioDeviceError as e: print('ERROR:', e)\n")
    env = dict(os.environ, JACK_DEFAULT_SERVER="robopatient-no-such-server", JACK_NO_START_SERVER="1")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=60, cwd=tmp_path)
    if "HAS-DEVICES" in out.stdout:
        pytest.skip("this machine has a real output device")
    assert out.returncode == 0, out.stderr
    assert "ERROR: no audio output device found" in out.stdout
    assert "Devices found:" in out.stdout and "(none)" in out.stdout
    assert "--audio none" in out.stdout
