"""A bad value in a config file: every command that takes --config stops with exit 2 and names
the key, before it touches a device or a folder."""

from __future__ import annotations

import pytest

COMMANDS = {
    "session run": ["session", "run", "--fast", "--autopilot", "parametric", "--participant", "P1",
                    "--out", "DATA"],
    "monitor": ["monitor", "--duration", "1"],
    "analyze": ["analyze", "ANY", "--out", "REPORT"],
    "kiosk": ["kiosk", "--demo", "--exit-after", "1"],
    "bench soak": ["bench", "soak", "--minutes", "0.1"],
}
BAD = {
    "out of range": ("[signal]\ndead_band_n = -1.0\n", r"signal\.dead_band_n: -1\.0 is out of range"),
    "not a number": ('[session]\nbreak_s = "long"\n', r"session\.break_s"),
    "non-finite": ("[signal]\ndead_band_n = nan\n", r"signal\.dead_band_n"),
    "unknown key": ("[session]\ntrials = 3\n", r"session\.trials: unknown key"),
    "not TOML": ("[session\n", r"bad\.toml"),
    "keys that cannot work together": ("[learning]\nstop_window = 8\nstop_min_agree = 9\n",
                                       r"learning\.stop_min_agree, learning\.stop_window: 9 Agree answers can never"),
}


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("bad", BAD)
def test_bad_config_value_is_exit_2_naming_the_key(faults, tmp_path, command, bad):
    import re
    text, message = BAD[bad]
    config = tmp_path / "bad.toml"
    config.write_text(text)
    args = [a.replace("ANY", str(tmp_path)).replace("REPORT", str(tmp_path / "report"))
            .replace("DATA", str(tmp_path / "data")) for a in COMMANDS[command]]
    res = faults.robopatient(*args, "--config", config, timeout=60)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert re.search(message, res.stderr), res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "data").exists() and not (tmp_path / "report").exists()
