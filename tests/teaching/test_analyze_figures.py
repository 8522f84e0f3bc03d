"""`robopatient analyze` draws the teaching exams: score by case, coverage, press forces by band and
each trainee's progress, as PNGs with the numbers they plot beside them, listed in summary.json."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from robopatient.teaching import exam_log
from robopatient.teaching.abdomen import REGIONS

from .conftest import teach_json

pytestmark = pytest.mark.slow  # a cohort of exams runs as commands, then is analysed

FIGURES = ("teaching_scores", "teaching_coverage", "teaching_forces", "teaching_progress")
# trainee, scripted style, case: ana and ben get better, cy sits two cases once each
COHORT = (("ana", "careless", "appendicitis"), ("ana", "random", "normal"), ("ana", "systematic", "appendicitis"),
          ("ben", "careless", "normal"), ("ben", "systematic", "cholecystitis"), ("cy", "systematic", "peritonitis"))


def analyze(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", "analyze", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def cohort(tmp_path_factory) -> tuple[Path, dict[Path, dict]]:
    """Real exam folders from `teach run` with the scripted trainees: {folder: debrief}."""
    data = tmp_path_factory.mktemp("cohort") / "exams"
    debriefs = {}
    for trainee, style, case in COHORT:
        folder, d = teach_json("--case", case, "--trainee", style, "--fast", "--trainee-id", trainee,
                               "--out", str(data))
        debriefs[folder.resolve()] = d
    return data, debriefs


def _png(path: Path) -> tuple[int, int]:
    with Image.open(path) as img:
        img.verify()  # a whole, valid PNG
    with Image.open(path) as img:
        assert img.format == "PNG"
        colours = np.unique(np.asarray(img.convert("RGB")).reshape(-1, 3), axis=0)
        assert len(colours) > 50, path  # a drawing, not a blank page
        return img.size


def test_the_figures_and_the_numbers_behind_them(cohort, tmp_path):
    data, debriefs = cohort
    proc = analyze(str(data), "--out", str(tmp_path / "report"), "--json")
    assert proc.returncode == 0, proc.stderr
    head = json.loads(proc.stdout)
    assert json.loads((tmp_path / "report" / "summary.json").read_text()) == head
    assert head["teaching"]["figures"] == list(FIGURES) and head["teaching"]["n_in_figures"] == len(COHORT)
    figures = tmp_path / "report" / "figures"
    for name in FIGURES:
        assert head["figures"][name] == str(figures / f"{name}.png")
        width, height = _png(figures / f"{name}.png")
        assert 500 <= width <= 3000 and 300 <= height <= 2000, (name, width, height)
    html = (tmp_path / "report" / "report.html").read_text()
    assert all(f"src='figures/{name}.png'" in html for name in FIGURES)
    table = {name: json.loads((figures / f"{name}.json").read_text()) for name in FIGURES}

    # scores: one row per exam, as its debrief; per case the count and the median
    scores = {Path(r["folder"]).resolve(): r for r in table["teaching_scores"]["exams"]}
    assert scores.keys() == debriefs.keys()
    for folder, d in debriefs.items():
        assert (scores[folder]["score"], scores[folder]["verdict"], scores[folder]["case"]) == \
               (d["score"], d["verdict"], d["case"])
    by_case = {r["case"]: r for r in table["teaching_scores"]["cases"]}
    appendicitis = [d["score"] for d in debriefs.values() if d["case"] == "appendicitis"]
    assert by_case["appendicitis"]["n"] == 2 and by_case["appendicitis"]["median"] == pytest.approx(
        float(np.median(appendicitis)))
    assert by_case["appendicitis"]["passed"] == sum(d["verdict"] == "pass" for d in debriefs.values()
                                                    if d["case"] == "appendicitis")
    assert table["teaching_scores"]["pass_mark"] == 75.0  # the shipped configuration the exams ran with

    # coverage: per exam the fractions, per region the counts, from the debriefs' coverage
    cover = {Path(r["folder"]).resolve(): r for r in table["teaching_coverage"]["exams"]}
    for folder, d in debriefs.items():
        c = d["coverage"]
        assert cover[folder]["light"] == pytest.approx(len(c["light"]) / 9)
        deep = [r for r in c["deep_required"] if r in c["deep"]]
        assert cover[folder]["deep"] == (pytest.approx(len(deep) / len(c["deep_required"])) if c["deep_required"]
                                         else None)
    assert cover[next(f for f, d in debriefs.items() if d["case"] == "peritonitis")]["deep"] is None  # light only
    regions = {r["region"]: r for r in table["teaching_coverage"]["regions"]}
    assert list(regions) == list(REGIONS)
    for r in REGIONS:
        assert regions[r]["light"] == sum(r in d["coverage"]["light"] for d in debriefs.values())
        assert regions[r]["deep_appropriate"] == sum(r in d["coverage"]["deep_required"] for d in debriefs.values())

    # forces: every press of every exam with its band, and the band limits the exams were judged by
    forces = table["teaching_forces"]
    assert len(forces["presses"]) == sum(len(d["presses"]) for d in debriefs.values())
    assert forces["limits_n"] == next(iter(debriefs.values()))["bands"]
    for band in ("light", "intermediate", "deep"):
        peaks = [p["peak_n"] for d in debriefs.values() for p in d["presses"] if p["band"] == band]
        assert forces["bands"][band]["presses"] == len(peaks)
        assert forces["bands"][band]["max_n"] == (max(peaks) if peaks else None)
    assert forces["bands"]["light"]["presses"] > 0 and forces["bands"]["deep"]["presses"] > 0

    # progress: each trainee's exams in the order taken, with their scores
    progress = {t["trainee"]: t["exams"] for t in table["teaching_progress"]["trainees"]}
    assert sorted(progress) == ["ana", "ben", "cy"]
    for trainee in progress:
        mine = [(folder, d) for folder, d in debriefs.items() if d["trainee"] == trainee]  # run in this order
        assert [Path(e["folder"]).resolve() for e in progress[trainee]] == [f for f, _ in mine]
        assert [e["score"] for e in progress[trainee]] == [d["score"] for _, d in mine]
        assert [e["n"] for e in progress[trainee]] == list(range(1, len(mine) + 1))
    assert progress["ana"][-1]["score"] > progress["ana"][0]["score"]  # careless, then systematic


def test_a_broken_or_unfinished_exam_is_left_out_and_named(cohort, tmp_path):
    data, debriefs = cohort
    copy = tmp_path / "exams"
    shutil.copytree(data, copy, symlinks=True)
    folders = sorted(p for p in copy.iterdir() if (p / exam_log.META).is_file())
    broken, cut = folders[0], folders[1]
    d = json.loads((broken / exam_log.DEBRIEF).read_text())
    d["presses"] = [{"peak_n": "hard", "band": "deep"}]  # not what the kiosk writes
    (broken / exam_log.DEBRIEF).write_text(json.dumps(d))
    (cut / exam_log.DEBRIEF).unlink()  # as a crash leaves it
    proc = analyze(str(copy), "--out", str(tmp_path / "report"), "--json")
    assert proc.returncode == 0, proc.stderr
    assert f"exam left out of the figures: {broken / exam_log.DEBRIEF}" in proc.stderr
    assert "peak_n" in proc.stderr
    head = json.loads(proc.stdout)
    assert head["teaching"]["n_exams"] == len(COHORT) and head["teaching"]["n_in_figures"] == len(COHORT) - 2
    scores = json.loads((tmp_path / "report" / "figures" / "teaching_scores.json").read_text())
    assert {Path(r["folder"]).name for r in scores["exams"]} == {p.name for p in folders[2:]}
