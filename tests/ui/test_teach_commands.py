"""`robopatient kiosk --mode teach` as a user runs it."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import pytest
from PySide6.QtGui import QImage

from robopatient.ui import cli_kiosk as kiosk


def _kiosk(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    return subprocess.run([sys.executable, "-m", "robopatient", "kiosk", *argv], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.mark.realtime
def test_scripted_trainee_screenshot_of_the_debrief_and_the_console(tmp_path, px, screenshots):
    shot = tmp_path / "teach.png"
    proc = _kiosk("--mode", "teach", "--demo", "--trainee", "systematic", "--case", "appendicitis",
                  "--data-dir", str(tmp_path / "exams"), "--screenshot", str(shot), "--exit-after", "20",
                  "--speed", "40")  # the exam ends well before, even on a loaded machine
    assert proc.returncode == 0, proc.stderr
    console = tmp_path / "teach-operator.png"
    t, o = QImage(str(shot)), QImage(str(console))
    assert (t.width(), t.height()) == (1280, 800) and (o.width(), o.height()) == (1500, 900)
    assert px.distinct_colours(px.image_array(t)) > 50 and px.distinct_colours(px.image_array(o)) > 50
    t.save(str(screenshots / "teach-command-debrief.png"))
    exams = [p for p in (tmp_path / "exams").iterdir() if p.is_dir()]
    assert len(exams) == 1
    d = json.loads((exams[0] / "debrief.json").read_text())  # the exam ended: the screenshot is its debrief
    assert d["case"] == "appendicitis" and d["answer"]["correct"]


@pytest.mark.realtime
def test_kiosk_mode_in_the_config_opens_the_teaching_kiosk(tmp_path):
    cfg = tmp_path / "teach.toml"
    cfg.write_text('[kiosk]\nmode = "teach"\n')
    shot = tmp_path / "start.png"
    proc = _kiosk("--config", str(cfg), "--demo", "--data-dir", str(tmp_path / "exams"), "--screenshot", str(shot),
                  "--exit-after", "1")
    assert proc.returncode == 0, proc.stderr
    assert "exam logs in" in proc.stdout and "session logs" not in proc.stdout
    assert QImage(str(shot)).width() == 1280


def _args(**kw) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    kiosk.add_arguments(parser)
    ns = parser.parse_args([])
    for k, v in kw.items():
        setattr(ns, k, v)
    return ns


@pytest.mark.parametrize("kw, fragment", [
    ({"trainee": "systematic"}, "--trainee only apply to --mode teach"),
    ({"case": "appendicitis", "assessment": True}, "--case, --assessment only apply to --mode teach"),
    ({"mode": "teach", "autopilot": ["parametric"]}, "--autopilot only apply to --mode study"),
    ({"mode": "teach", "participant": "P1"}, "--participant only apply to --mode study"),
    ({"mode": "teach", "speed": 5.0}, "(teaching: --trainee)"),
    ({"mode": "teach", "trainee": "systematic", "source": "serial"}, "--trainee presses the emulated plate"),
    ({"mode": "teach", "demo": True, "trainee": "lazy", "exit_after": 0.0}, "unknown trainee 'lazy'"),
    ({"mode": "teach", "demo": True, "case": "gout", "exit_after": 0.0}, "--case gout"),
])
def test_teaching_kiosk_refuses_bad_options(kw, fragment, capsys, qapp):
    assert kiosk.run(_args(**kw)) == 2
    assert fragment in capsys.readouterr().err


def test_bad_kiosk_mode_in_the_config(tmp_path, capsys):
    bad = tmp_path / "k.toml"
    bad.write_text('[kiosk]\nmode = "exam"\n')
    assert kiosk.run(_args(config=str(bad))) == 2
    assert "kiosk.mode: 'exam' is not allowed" in capsys.readouterr().err


@pytest.mark.realtime
def test_bench_ui_reports_the_teaching_screen(qapp, capsys):
    from robopatient.ui import cli_bench as bench
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    args = parser.parse_args(["--json", "--seconds", "0.5", "--paper-updates", "1", "--interactive-updates", "1",
                              "--teach-seconds", "3"])  # a press counts once released
    assert bench.run(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["teach_frames"] > 20 and out["teach_paints"] > 20  # the trainee screen really painted
    assert 0 < out["teach_frame_ms_median"] < 1000 and 0 < out["teach_frame_cpu_ms_median"] < 1000
    assert 0 < out["teach_force_to_screen_ms_median"] < 1000
    assert out["teach_regions_covered"] >= 1  # the exam ran: the presses covered regions


def test_the_demo_press_is_harder_the_longer_it_is_held():
    from robopatient.config import Config
    from robopatient.teaching.abdomen import AbdomenMap
    from robopatient.ui.teach.kiosk import demo_profile
    cfg = Config()
    hand = demo_profile(cfg)
    x, y = AbdomenMap.from_config(cfg.teaching.abdomen).region_centre_mm("epigastric")
    hand.force_at(0.0)
    hand.set_pressed(True, x, y)
    totals = [float(hand.force_at(t).sum()) for t in (0.5, 1.0, 2.0, 4.0, 8.0)]
    assert all(a < b for a, b in zip(totals, totals[1:]))  # harder while held
    assert totals[0] < cfg.teaching.light_max_n and totals[-1] > cfg.teaching.safe_limit_n
    hand.set_pressed(False)
    assert float(hand.force_at(10.0).sum()) < 1.0  # and it lets go
