"""`robopatient kiosk` and `robopatient bench ui` as a user runs them."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys

import pytest
from PySide6.QtGui import QImage

from robopatient.ui import cli_bench, cli_kiosk


@pytest.mark.realtime
def test_demo_screenshot_and_exit(tmp_path, px):
    shot = tmp_path / "shots" / "demo.png"
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    proc = subprocess.run([sys.executable, "-m", "robopatient", "kiosk", "--demo", "--data-dir", str(tmp_path / "data"),
                           "--screenshot", str(shot), "--exit-after", "4"],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    operator = tmp_path / "shots" / "demo-operator.png"
    assert shot.is_file() and operator.is_file()
    p, o = QImage(str(shot)), QImage(str(operator))
    assert (p.width(), p.height()) == (1280, 800) and (o.width(), o.height()) == (1500, 900)
    assert px.distinct_colours(px.image_array(p)) > 50 and px.distinct_colours(px.image_array(o)) > 50
    sessions = [p for p in (tmp_path / "data").iterdir() if p.is_dir()]  # beside them: kiosk.lock
    assert len(sessions) == 1 and (sessions[0] / "session.json").is_file()  # the demo session ran


def _args(**kw) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    cli_kiosk.add_arguments(parser)
    ns = parser.parse_args([])
    for k, v in kw.items():
        setattr(ns, k, v)
    return ns


@pytest.mark.parametrize("kw, fragment", [
    ({"screenshot": "x.png"}, "--screenshot needs --exit-after"),
    ({"start": True}, "--start needs --participant"),
    ({"speed": 10.0}, "add --autopilot"),
    ({"autopilot": ["parametric"], "source": "serial"}, "presses the emulated plate"),
    ({"exit_after": -1.0}, "--exit-after must be a number of seconds >= 0"),
])
def test_kiosk_refuses_bad_options(kw, fragment, capsys):
    assert cli_kiosk.run(_args(**kw)) == 2
    assert fragment in capsys.readouterr().err


def test_kiosk_bad_config_file(tmp_path, capsys):
    bad = tmp_path / "k.toml"
    bad.write_text("[ui]\nrotation_deg = 45\n")
    assert cli_kiosk.run(_args(config=str(bad))) == 2
    assert "ui.rotation_deg: 45 is not allowed" in capsys.readouterr().err


def test_operator_screenshot_path():
    assert cli_kiosk.operator_path("out/shot.png").as_posix() == "out/shot-operator.png"
    assert cli_kiosk.operator_path("shot").as_posix() == "shot-operator.png"


@pytest.fixture(scope="module")
def bench_ui(qapp) -> dict:
    """One `bench ui --json` run (short), its JSON."""
    parser = argparse.ArgumentParser()
    cli_bench.add_arguments(parser)
    args = parser.parse_args(["--json", "--seconds", "0.7", "--paper-updates", "1", "--interactive-updates", "2"])
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert cli_bench.run(args) == 0
    return json.loads(printed.getvalue())


@pytest.mark.realtime
def test_bench_ui_runs_and_reports(bench_ui):
    out = bench_ui
    assert out["frames"] > 10 and 0 < out["frame_ms_median"] < 1000
    assert out["force_to_screen_ms_median"] > 0
    assert out["paper_updates"] == 1 and out["interactive_updates"] == 2
    assert out["ui_block_ms_max_during_learning"] > 0


@pytest.mark.realtime
def test_bench_ui_judges_the_start_of_a_session_on_its_own(bench_ui):
    """From Start pressed to the first main trial's sound: its own UI-block figure and verdict."""
    out = bench_ui
    start = out["ui_block_ms_max_session_start"]
    assert 0 < start < 5000  # generous: this machine stalls at random; the target (50 ms) is the bench's
    assert out["session_start_to_stimulus_s"] > 2.0  # the tare (2 s) and the practice trials come first
    assert out["start_session_call_ms"] > 0  # the folder is written meanwhile; the windows go on drawing
    verdict = next(v for v in out["verdicts"] if v["key"] == "ui_block_ms_max_session_start")
    assert verdict["value"] == start and verdict["bound"] == 50.0
    assert verdict["verdict"] == ("PASS" if start <= 50.0 else "FAIL")
    gaps = out["heartbeat_gaps"]  # every heartbeat gap after Start counted in one of the three figures
    assert gaps["session_start"] > 1000 and gaps["during_learning"] > 0 and gaps["outside_learning"] > 0
    assert all(b["phase"] in gaps and b["ms"] > 50.0 for b in out["ui_blocks_over_target"])
