"""Pictures of an exam: `teach run` leaves debrief.png (the kiosk's own debrief drawing, offscreen) beside
debrief.json, and `teach report` draws past exams."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest


def robopatient(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def pixels(path) -> np.ndarray:
    from PySide6.QtGui import QImage
    img = QImage(str(path)).convertToFormat(QImage.Format_ARGB32)
    arr = np.frombuffer(img.constBits(), np.uint8, count=img.sizeInBytes())
    return arr.reshape(img.height(), img.bytesPerLine() // 4, 4)[:, :img.width()].copy()


@pytest.fixture(scope="module")
def exam(tmp_path_factory):
    out = tmp_path_factory.mktemp("exams")
    run = robopatient("teach", "run", "--case", "appendicitis", "--trainee", "systematic", "--fast", "--out", out)
    assert run.returncode == 0, run.stderr
    (folder,) = [p for p in out.iterdir() if (p / "debrief.json").is_file()]
    return folder, run


@pytest.mark.slow
def test_teach_run_leaves_a_debrief_picture_with_map_force_and_checklist(exam):
    folder, run = exam
    png = folder / "debrief.png"
    assert png.is_file() and f"debrief picture: {png}" in run.stdout
    a = pixels(png)
    h, w = a.shape[:2]
    assert (w, h) == (1600, 1000)
    left, right_top = a[h // 8: h * 3 // 4, : w * 2 // 5], a[h // 10: h // 3, w * 2 // 5:]
    def colours(x):
        return len(np.unique(x.reshape(-1, 4)[::5], axis=0))
    assert colours(left) > 20  # the map with its regions and the hand's path
    assert colours(right_top) > 20  # the force trace over its bands
    green = (a[..., 1].astype(int) - a[..., 0] > 60) & (a[..., 1].astype(int) - a[..., 2] > 60)
    assert green[h // 2:, w * 2 // 5: w // 2].sum() > 200  # the checklist's ticks


def test_teach_report_draws_past_exams_the_same(exam, tmp_path):
    folder, _ = exam
    res = robopatient("teach", "report", folder.parent, "--out", tmp_path / "pictures")
    assert res.returncode == 0, res.stderr
    drawn = tmp_path / "pictures" / f"{folder.name}.png"
    assert drawn.is_file()
    assert np.array_equal(pixels(drawn), pixels(folder / "debrief.png"))


def test_teach_report_without_exams_says_so(tmp_path):
    res = robopatient("teach", "report", tmp_path, "--out", tmp_path / "pictures")
    assert res.returncode == 2 and "no exam with a debrief.json" in res.stderr
