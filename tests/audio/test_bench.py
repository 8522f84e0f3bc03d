"""`robopatient bench audio --json` on the session's JACK server."""

from __future__ import annotations

import json

import pytest

from robopatient.cli import main

pytestmark = pytest.mark.jack


def test_bench_audio_json(jack_server, capsys):
    assert main(["bench", "audio", "--json", "--triggers", "10", "--jack-server", jack_server.name]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("trigger_to_output_ms_median", "trigger_to_output_ms_p90", "stream_latency_ms",
                "render_all_s", "trigger_to_dac_ms_median"):
        assert isinstance(result[key], float), key
    assert result["variants_rendered"] == 192  # 2 voices x 6 tracks (3 study, 3 graded) x 16
    assert result["measured"] >= 7
    # generous bounds (the machine stalls); the printed numbers are the benchmark
    assert 0 <= result["trigger_to_output_ms_median"] < 30
    assert result["trigger_to_output_ms_median"] <= result["trigger_to_output_ms_p90"]
    assert result["trigger_to_dac_ms_median"] > result["trigger_to_output_ms_median"]
    assert 0 < result["render_all_s"] < 10


def test_bench_without_jackd_says_why(monkeypatch, capsys):
    monkeypatch.setattr("shutil.which", lambda name: None)
    assert main(["bench", "audio", "--json"]) == 2
    assert "jackd is not installed" in capsys.readouterr().err
