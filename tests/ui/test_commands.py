"""`robopatient kiosk` and `robopatient bench ui` as a user runs them."""

from __future__ import annotations

import argparse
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


@pytest.mark.realtime
def test_bench_ui_runs_and_reports(qapp, capsys):
    parser = argparse.ArgumentParser()
    cli_bench.add_arguments(parser)
    args = parser.parse_args(["--json", "--seconds", "0.7", "--paper-updates", "1", "--interactive-updates", "2"])
    assert cli_bench.run(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] > 10 and 0 < out["frame_ms_median"] < 1000
    assert out["force_to_screen_ms_median"] > 0
    assert out["paper_updates"] == 1 and out["interactive_updates"] == 2
    assert out["ui_block_ms_max_during_learning"] > 0
