"""Audio fixtures: a private JACK dummy server for the session, a loopback recorder, players.

`jack_server` starts `jackd --no-realtime -d dummy -r 48000 -p 256` under a unique server name
(so parallel runs of other engineers do not clash) before any stream is opened, and points
PortAudio at it; it stops when the last test of tests/audio is done. Without jackd the JACK tests skip
with a "missing tool:" reason (a failure under CI=true: tests/conftest.py).
"""

from __future__ import annotations

import os
import shutil

import pytest

from robopatient.audio import loopback
from robopatient.audio.bank import VoiceBank, load_bank
from robopatient.config import AudioConfig


@pytest.fixture(scope="package")
def jack_server():
    if shutil.which("jackd") is None:
        pytest.skip("missing tool: jackd is not installed (apt-get install jackd2 libportaudio2)")
    previous = os.environ.get("JACK_DEFAULT_SERVER")
    server = loopback.JackServer(rate=48_000, period=256)
    try:
        server.start()
    except loopback.JackUnavailable as exc:
        pytest.skip(f"missing tool: {exc}")
    loopback.use_server(server.name)
    yield server
    loopback.release_portaudio()
    server.stop()
    if previous is None:
        os.environ.pop("JACK_DEFAULT_SERVER", None)
    else:
        os.environ["JACK_DEFAULT_SERVER"] = previous
    import sys

    if "sounddevice" in sys.modules:  # leave PortAudio usable for later tests
        sys.modules["sounddevice"]._initialize()


@pytest.fixture(scope="package")
def recorder(jack_server):
    rec = loopback.LoopbackRecorder(jack_server.name, seconds=300.0)
    yield rec
    rec.close()


@pytest.fixture(scope="session")
def default_bank() -> VoiceBank:
    return load_bank()


@pytest.fixture()
def jack_config() -> AudioConfig:
    return AudioConfig(backend="sounddevice", samplerate=48_000, blocksize=256, channels=2)
