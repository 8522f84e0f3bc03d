"""The JACK dummy server helper and the PortAudio error paths on it."""

from __future__ import annotations

import dataclasses
import time

import pytest

from robopatient.audio import AudioDeviceError, open_player
from robopatient.audio.loopback import JackServer, JackUnavailable

pytestmark = pytest.mark.jack


def test_a_second_server_with_the_same_name_is_refused(jack_server):
    with pytest.raises(JackUnavailable, match="already running"):
        JackServer(name=jack_server.name).start()


def test_missing_jackd_is_named(monkeypatch):
    monkeypatch.setattr("shutil.which", lambda name: None)
    with pytest.raises(JackUnavailable, match="jackd is not installed"):
        JackServer().start()


def test_a_rate_the_device_refuses_is_a_clear_error(jack_server, default_bank, jack_config):
    jack_config = dataclasses.replace(jack_config, samplerate=44_100)  # the JACK server runs at 48 kHz
    with pytest.raises(AudioDeviceError, match=r"cannot open audio output 'system'.*Devices found:"):
        open_player(jack_config, default_bank)


def test_triggers_without_a_running_stream_are_dropped_not_blocked(jack_server, default_bank, jack_config):
    with open_player(jack_config, default_bank) as player:
        player._stream.stop()  # as if the device vanished: the callback no longer drains
        time.sleep(0.05)
        queued = [player.trigger(0) for _ in range(player.QUEUE)]
        late = player.trigger(0)
        assert late.dropped and late.onset_monotonic(0.1) is None
        assert not queued[-1].dropped and queued[-1].onset_monotonic(0.05) is None
        assert not player.running
