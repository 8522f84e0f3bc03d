"""The player API on the silent backend `none` (no stream): timing, ids, voices, errors."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from robopatient.audio import SilentPlayer, open_player
from robopatient.audio.player import QUEUE
from robopatient.config import AudioConfig, ConfigError, config_from_dict


@pytest.fixture()
def player(default_bank):
    return open_player(AudioConfig(backend="none"), default_bank)


def test_none_backend_keeps_block_timing(player):
    assert isinstance(player, SilentPlayer)
    period = 256 / 48_000
    for _ in range(5):
        tr = player.trigger(player.variant_id(0, 1, 2))
        onset = tr.onset_monotonic(0.0)
        assert onset is not None and tr.started
        assert tr.t_trigger < onset <= tr.t_trigger + 2 * period + 1e-9
        assert tr.onset_frame % 256 == 0
        assert tr.duration_s == pytest.approx(len(player.variant(tr.key)) / 48_000)
        time.sleep(0.003)


def test_opens_the_default_voices_with_no_bank():
    player = open_player(AudioConfig(backend="none"))
    assert player.voices == ["male", "female"] and player.voice == "male"
    assert sum(g.size for g in player.grids.values()) == 192  # 2 voices x 6 tracks x 16
    assert player.render_s < 10


def test_variant_ids_and_keys(player):
    vid = player.variant_id(2, 3, 1)
    assert vid == 2 * 16 + 3 * 4 + 1
    key = player.key(vid)
    assert (key.track, key.amplitude, key.pitch) == (2, 1 / 27, 0.9)
    assert player.prepare(2, 1 / 27, 0.9) == vid  # grid values are not rendered again


def test_set_voice_switches_the_variants(player):
    male = player.variant(0)
    player.set_voice("female")
    assert player.voice == "female" and not np.array_equal(player.variant(0), male)
    with pytest.raises(KeyError, match="voice 'child' is not in bank"):
        player.set_voice("child")


def test_continuous_actions_are_prepared_into_slots(player):
    vid = player.prepare(1, 0.5, 1.05)
    assert vid >= player.grid.size
    full = player.variant(player.prepare(1, 1.0, 1.05))
    assert np.allclose(player.variant(vid), 0.5 * full, atol=1e-7)
    assert player.trigger(vid).onset_monotonic(0.0) is not None
    # slots are recycled round-robin
    ids = [player.prepare(0, 0.2 + 0.01 * i, 1.0) for i in range(player.config.continuous_slots + 1)]
    assert ids[-1] == ids[0]
    with pytest.raises(IndexError, match="continuous slot"):
        player.key(vid)


def test_bad_triggers_are_refused(player):
    with pytest.raises(IndexError, match="variant id 999 is not rendered"):
        player.trigger(999)
    with pytest.raises(IndexError, match="variant id 98 is not rendered"):
        player.trigger(98)  # an empty continuous slot (the grid is 6 tracks x 16)
    with pytest.raises(KeyError, match="unknown cue 'gong'; cues: palpation_start"):
        player.play_cue("gong")
    with pytest.raises(IndexError, match="outside the grid"):
        player.variant_id(0, 4, 0)
    with pytest.raises(ValueError, match="amplitude 2.0 is outside"):
        player.prepare(0, 2.0, 1.0)


def test_cues_and_stop(player):
    tr = player.play_cue("break_start")
    assert tr.name == "break_start" and tr.duration_s > 0.5
    assert player.stop().onset_monotonic(0.0) is not None


def test_trigger_is_thread_safe(player):
    """Four threads trigger at once: every trigger gets its own serial, none is lost."""
    serials: list[int] = []
    lock = threading.Lock()

    def worker():
        for _ in range(50):
            tr = player.trigger(player.variant_id(0, 0, 0))
            with lock:
                serials.append(tr.serial)

    threads = [threading.Thread(target=worker) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(serials) == list(range(200))


def test_trigger_objects_are_reused_after_a_full_ring(player):
    first = player.trigger(0)
    for _ in range(QUEUE - 1):
        player.trigger(1)
    assert player.trigger(2) is first and first.key == 2


@pytest.mark.parametrize("values,match", [
    ({"samplerate": 0}, "audio.samplerate"), ({"channels": 0}, "audio.channels"),
    ({"latency": "fast"}, "audio.latency"), ({"latency": 5.0}, "audio.latency"),
    ({"pitches": [0.7, 9.0]}, "audio.pitches"), ({"amplitudes": [1.5]}, "audio.amplitudes"),
    ({"fade_ms": -1.0}, "audio.fade_ms"), ({"amplitudes": []}, "audio.amplitudes"),
    ({"pitches": []}, "audio.pitches"), ({"blocksize": -1}, "audio.blocksize"),
    ({"continuous_slots": -1}, "audio.continuous_slots"), ({"latency": 0}, "audio.latency")])
def test_bad_config_is_refused(values, match):
    with pytest.raises(ConfigError, match=match):
        config_from_dict({"audio": {"backend": "none", **values}})


def test_config_rejects_unknown_backend_at_load():
    with pytest.raises(ConfigError, match="audio.backend"):
        config_from_dict({"audio": {"backend": "alsa"}})


def test_prepare_refuses_what_it_cannot_render(default_bank):
    player = open_player(AudioConfig(backend="none", continuous_slots=0), default_bank)
    assert player.prepare(0, 1 / 3, 0.7) == player.variant_id(0, 1, 0)  # the grid still works
    with pytest.raises(ValueError, match="not on the grid and audio.continuous_slots is 0"):
        player.prepare(0, 0.5, 1.0)
    with pytest.raises(IndexError, match="track 6 is outside 0..5"):
        player.prepare(6, 0.5, 1.0)
