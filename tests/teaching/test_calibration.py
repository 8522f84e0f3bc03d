"""Force bands calibrated on the phantom in use: exams of an examiner on the emulator with a phantom
1.5 times as stiff give bands 1.5 times as high, and a good trainee on that phantom is judged right
with them and wrongly with the defaults."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from robopatient.clock import VirtualClock
from robopatient.config import Config, ConfigError, load_config
from robopatient.sources import open_source
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.calibration import CalibrationError, calibrate, calibration_toml
from robopatient.teaching.cases import shipped_cases
from robopatient.teaching.create import new_exam
from robopatient.teaching.scripted_trainee import ScriptedTrainee, load_trainee, systematic

from .conftest import teach

AMAP = AbdomenMap()
LIGHT = [8.0, 9.5, 8.5, 10.0, 9.0, 8.2, 9.8, 8.8, 9.3]  # an examiner's light pass (N), on the cases' phantom
DEEP = [27.0, 29.5, 26.0, 30.0, 28.0, 27.5, 29.0, 26.5, 28.5]
LIMIT = 40.0


def examiner_file(tmp_path: Path, scale: float, limit: bool = True) -> Path:
    """The documented procedure as a press file: a light pass, a deep pass, the limit press; on a
    phantom `scale` times as stiff every force is `scale` times as high for the same depth."""
    lines = ['answer = "none"']
    for r, f in zip(REGIONS, LIGHT):
        lines += ["[[press]]", f'region = "{r}"', f"force_n = {f * scale}", "hold_s = 1.0"]
    for r, f in zip(REGIONS, DEEP):
        lines += ["[[press]]", f'region = "{r}"', f"force_n = {f * scale}", "rise_s = 0.6", "hold_s = 1.0",
                  "release_s = 0.6"]
    if limit:
        lines += ["[[press]]", 'region = "umbilical"', f"force_n = {LIMIT * scale}", "rise_s = 1.0", "hold_s = 0.5"]
    path = tmp_path / f"examiner_{scale:g}.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def play(config: Config, data: Path, case: str, trainee: ScriptedTrainee):
    clock = VirtualClock()
    src = open_source(config, "emulator", clock=clock)
    src.start()
    engine = new_exam(config, src, shipped_cases()[case], clock=clock, data_dir=data)
    with engine:
        engine.run_virtual(trainee)
    src.close()
    return engine


def record(tmp_path: Path, scale: float) -> Path:
    engine = play(Config(), tmp_path / f"exams_{scale:g}", "normal", load_trainee(examiner_file(tmp_path, scale), AMAP))
    return engine.folder


@pytest.fixture(scope="module")
def calibrations(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cal")
    return tmp, {scale: calibrate([record(tmp, scale)]) for scale in (1.0, 1.5)}


def test_a_phantom_one_and_a_half_times_as_stiff_gives_bands_one_and_a_half_times_as_high(calibrations):
    _, cal = calibrations
    base, stiff = cal[1.0], cal[1.5]
    for key in ("light_max_n", "deep_min_n", "safe_limit_n", "force_scale"):
        assert getattr(stiff, key) / getattr(base, key) == pytest.approx(1.5, rel=0.10), key
    assert stiff.dwell_s == pytest.approx(base.dwell_s, rel=0.10)  # time does not scale with stiffness
    # and the values make sense on the phantom the cases were written for
    assert max(LIGHT) < base.light_max_n == base.deep_min_n < min(DEEP)
    assert base.safe_limit_n == pytest.approx(LIMIT, rel=0.05) and base.force_scale == pytest.approx(1.0, abs=0.1)
    assert len(base.light_peaks) == len(base.deep_peaks) == 9


@pytest.mark.slow
def test_a_good_trainee_on_the_stiff_phantom_passes_with_its_bands_and_fails_with_the_defaults(calibrations):
    tmp, cal = calibrations
    path = tmp / "stiff.toml"
    path.write_text(calibration_toml(cal[1.5]), encoding="utf-8")
    cfg_file = tmp / "kiosk.toml"
    cfg_file.write_text('[teaching]\ncalibration = "stiff.toml"\n', encoding="utf-8")
    calibrated = load_config(cfg_file)
    assert calibrated.teaching.safe_limit_n == pytest.approx(cal[1.5].safe_limit_n, abs=1e-3)
    case = shipped_cases()["cystitis"]
    # An examiner who palpates well (9 N light, 30 N deep on the cases' phantom) presses 1.5 x as hard here.
    good = [systematic(case, AMAP, light_n=13.5, deep_n=45.0) for _ in range(2)]
    with_bands = play(calibrated, tmp / "calibrated", "cystitis", good[0]).debrief.to_dict()
    with_defaults = play(Config(), tmp / "defaults", "cystitis", good[1]).debrief.to_dict()
    failed = {c["id"] for c in with_bands["checklist"] if not c["passed"]}
    assert with_bands["verdict"] == "pass" and not failed, with_bands["checklist"]
    assert with_bands["time_above_limit_s"] == 0.0 and with_bands["coverage"]["intermediate_presses"] == 0
    severe = Config().teaching.levels[2]
    assert with_bands["pain_summary"]["peak"] < severe  # the case hurts as on its own phantom
    failed_default = {c["id"] for c in with_defaults["checklist"] if not c["passed"] and c["critical"]}
    assert with_defaults["verdict"] == "fail" and "safe_force" in failed_default
    assert with_defaults["time_above_limit_s"] > 1.0
    assert with_defaults["pain_summary"]["peak"] >= severe  # uncalibrated, the same exam hurts far more


def test_exams_that_do_not_follow_the_procedure_are_refused_with_the_reason(tmp_path):
    no_limit = play(Config(), tmp_path / "a", "normal", load_trainee(examiner_file(tmp_path, 1.0, limit=False), AMAP))
    with pytest.raises(CalibrationError, match="must be the limit"):
        calibrate([no_limit.folder])
    flat = tmp_path / "flat.toml"
    flat.write_text('answer = "none"\n' + "".join(f'[[press]]\nregion = "{r}"\nforce_n = 9.0\n' for r in REGIONS),
                    encoding="utf-8")
    engine = play(Config(), tmp_path / "b", "normal", load_trainee(flat, AMAP))
    with pytest.raises(CalibrationError, match="not clearly deeper|do not fall"):
        calibrate([engine.folder])
    few = tmp_path / "few.toml"
    few.write_text('answer = "none"\n[[press]]\nregion = "umbilical"\nforce_n = 9.0\n', encoding="utf-8")
    engine = play(Config(), tmp_path / "c", "normal", load_trainee(few, AMAP))
    with pytest.raises(CalibrationError, match="found 1 presses.*light pass, a deep pass"):
        calibrate([engine.folder])
    with pytest.raises(CalibrationError, match="cannot read the exam's samples"):
        calibrate([tmp_path / "nowhere"])


@pytest.mark.parametrize("text,words", [
    ("[teaching]\ncolour = 1\n", "teaching.colour: not a calibrated setting"),
    ("[teaching]\nsafe_limit_n = -5\n", "safe_limit_n"),
    ("[audio]\nvolume = 1\n", "expected one [teaching] table"),
    ("[teaching\n", "not valid TOML"),
])
def test_a_bad_calibration_file_is_refused_naming_it(tmp_path, text, words):
    (tmp_path / "bands.toml").write_text(text, encoding="utf-8")
    cfg = tmp_path / "kiosk.toml"
    cfg.write_text('[teaching]\ncalibration = "bands.toml"\n', encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(cfg)
    assert "bands.toml" in str(info.value) and words in str(info.value)
    cfg.write_text('[teaching]\ncalibration = "missing.toml"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(cfg)


def test_teach_calibrate_command_writes_a_file_the_config_loads(calibrations, tmp_path):
    tmp, _ = calibrations
    folders = sorted((tmp / "exams_1.5").iterdir())
    out = tmp_path / "bands.toml"
    proc = teach("calibrate", "--from", *map(str, folders), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "safe_limit_n = 6" in proc.stdout
    cfg = tmp_path / "kiosk.toml"
    cfg.write_text(f'[teaching]\ncalibration = "{out.name}"\n', encoding="utf-8")
    loaded = load_config(cfg).teaching
    assert loaded.force_scale == pytest.approx(1.5, rel=0.1)
    assert dataclasses.replace(loaded, calibration="") != Config().teaching
    bad = teach("calibrate", "--from", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x.toml"))
    assert bad.returncode == 2 and "cannot read" in bad.stderr and not (tmp_path / "x.toml").exists()
