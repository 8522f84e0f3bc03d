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


def _args(command: str, tmp_path) -> list[str]:
    return [a.replace("ANY", str(tmp_path)).replace("REPORT", str(tmp_path / "report"))
            .replace("DATA", str(tmp_path / "data")) for a in COMMANDS[command]]


# In process: `cli.main` is what the `robopatient` entry point runs; a new interpreter per cell of
# the matrix would add nothing but its start-up time (the real process is checked once per bad value below).
@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("bad", BAD)
def test_bad_config_value_is_exit_2_naming_the_key(tmp_path, capsys, command, bad):
    import re

    from robopatient import cli
    text, message = BAD[bad]
    config = tmp_path / "bad.toml"
    config.write_text(text)
    code = cli.main([*_args(command, tmp_path), "--config", str(config)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert re.search(message, err), err
    assert not (tmp_path / "data").exists() and not (tmp_path / "report").exists()


@pytest.mark.parametrize("bad", BAD)
def test_bad_config_value_stops_the_real_process_with_exit_2(faults, tmp_path, bad):
    """As a user types it: the process's exit status and what it prints (no traceback)."""
    import re
    text, message = BAD[bad]
    config = tmp_path / "bad.toml"
    config.write_text(text)
    res = faults.robopatient(*_args("session run", tmp_path), "--config", config, timeout=60)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert re.search(message, res.stderr), res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "data").exists()
