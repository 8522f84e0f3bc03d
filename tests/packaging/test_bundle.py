"""Build the Linux one-folder bundle with packaging/build.sh and run it with no Python of ours:
`--version`, the self-test on the emulator (which must pass), the self-test on a real PortAudio
stream (JACK dummy), the kiosk's first frame, and the kiosk autostart unit installed against it.

Slow (a few minutes on two cores), and part of the CI run. Size, build time and start-up time go
to test-output/bundle-report.json and to the terminal.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import robopatient
from robopatient.config import Config, load_config

REPO = Path(__file__).resolve().parents[2]
DIST = REPO / "dist"
BUNDLE = DIST / "robopatient"
EXE = BUNDLE / ("robopatient.exe" if sys.platform == "win32" else "robopatient")
MAX_BYTES = 1_000_000_000  # the target: < 1 GB
REPORT: dict = {}

pytestmark = [pytest.mark.packaging, pytest.mark.skipif(sys.platform != "linux", reason="the Linux bundle")]


def _folder_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file() and not p.is_symlink())


def _bundle_env(**extra: str) -> dict:
    """No trace of the development install: not our venv's Python path, not our sources."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PATH"] = "/usr/bin:/bin"
    env.update(extra)
    return env


def _run(*args: str, cwd: Path, timeout: float = 180, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(EXE), *args], capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env=_bundle_env(**env))


@pytest.fixture(scope="module")
def show(pytestconfig):
    """Print to the terminal even when the test passes: CI's output must show the numbers."""
    capture = pytestconfig.pluginmanager.getplugin("capturemanager")

    def show(text: str) -> None:
        with capture.global_and_fixture_disabled():
            print(text, flush=True)

    return show


@pytest.fixture(scope="module")
def bundle(test_output, show):
    t0 = time.monotonic()
    build = subprocess.run([str(REPO / "packaging" / "build.sh")], cwd=REPO, capture_output=True,
                           text=True, timeout=1800)
    REPORT["build_s"] = round(time.monotonic() - t0, 1)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-6000:]
    assert EXE.is_file()
    REPORT["bundle_bytes"] = _folder_bytes(BUNDLE)
    show(f"\n== bundle {BUNDLE}: {REPORT['bundle_bytes'] / 1e6:.0f} MB, built in {REPORT['build_s']} s")
    yield BUNDLE
    (test_output / "bundle-report.json").write_text(json.dumps(REPORT, indent=1), encoding="utf-8")
    show(f"\n== bundle report: test-output/bundle-report.json "
         f"({ {k: v for k, v in REPORT.items() if k != 'selftest_table'} })")


def test_bundle_is_under_one_gigabyte(bundle):
    assert REPORT["bundle_bytes"] < MAX_BYTES, f"{REPORT['bundle_bytes'] / 1e6:.0f} MB"


def test_bundle_holds_voices_config_and_recipes(bundle):
    internal = bundle / "_internal"
    voices = internal / "robopatient" / "data" / "voices"
    assert sorted(p.name for p in voices.glob("*.wav")) == \
        sorted(p.name for p in (REPO / "host" / "robopatient" / "data" / "voices").glob("*.wav"))
    assert (voices / "bank.toml").is_file()
    cases = internal / "robopatient" / "data" / "cases"  # the teaching kiosk's clinical cases
    assert sorted(p.name for p in cases.glob("*.toml")) == \
        sorted(p.name for p in (REPO / "host" / "robopatient" / "data" / "cases").glob("*.toml"))
    assert load_config(bundle / "robopatient.toml") == Config()
    for recipe in ("linux/robopatient-kiosk.service", "linux/robopatient-kiosk.desktop",
                   "linux/install-kiosk.sh", "windows/install-kiosk-task.ps1", "windows/robopatient-kiosk.ps1",
                   "teaching-kiosk.toml"):
        assert (bundle / "deploy" / recipe).is_file(), recipe
    assert (bundle / "docs" / "deployment.md").is_file()
    # CPU torch only, and none of the parts the spec drops
    assert not list(internal.rglob("libtorch_cuda*")) and not (internal / "torch" / "test").exists()


def test_version_from_the_bundle(bundle, tmp_path):
    out = _run("--version", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"robopatient {robopatient.__version__}"


def test_selftest_from_the_bundle_passes_on_the_emulator(bundle, tmp_path, show):
    out = _run("selftest", "--source", "emulator", "--audio", "none", "--display", "offscreen",
               "--data-dir", str(tmp_path / "data"), cwd=tmp_path)
    REPORT["selftest_table"] = out.stdout
    show("\n== robopatient selftest --source emulator --audio none (from the bundle)\n" + out.stdout)
    assert out.returncode == 0, out.stdout + out.stderr[-3000:]
    assert out.stdout.count(" PASS ") >= 7 and " FAIL " not in out.stdout


def test_selftest_from_the_bundle_fails_on_a_missing_board(bundle, tmp_path):
    out = _run("selftest", "--source", "serial", "--port", "/dev/robopatient-no-such-port", "--audio",
               "none", "--display", "offscreen", "--data-dir", str(tmp_path), cwd=tmp_path)
    assert out.returncode == 1
    assert "board link         FAIL" in out.stdout and "remedy: Plug the board" in out.stdout


@pytest.mark.jack
def test_bundled_portaudio_plays_on_a_real_stream(bundle, tmp_path):
    from robopatient.audio import loopback
    if shutil.which("jackd") is None:
        pytest.skip("missing tool: jackd is not installed (apt-get install jackd2)")
    with loopback.JackServer(rate=48_000, period=256) as server:
        out = _run("selftest", "--json", "--audio", "sounddevice", "--display", "offscreen",
                   "--data-dir", str(tmp_path), cwd=tmp_path, JACK_DEFAULT_SERVER=server.name)
    audio = {r["name"]: r for r in json.loads(out.stdout)}["audio output"]
    REPORT["audio_jack"] = audio["detail"]
    assert audio["outcome"] == "PASS", audio


def test_kiosk_first_frame_from_the_bundle(bundle, tmp_path, test_output, show):
    shot = tmp_path / "kiosk.png"
    launched, t0 = time.time(), time.monotonic()
    out = _run("kiosk", "--demo", "--screenshot", str(shot), "--exit-after", "0", cwd=tmp_path,
               timeout=120, QT_QPA_PLATFORM="offscreen")
    wall = time.monotonic() - t0
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    assert shot.is_file() and shot.stat().st_size > 1000
    # Start-up to the first frame: from launch to the screenshot file written.
    REPORT["kiosk_first_frame_s"] = round(shot.stat().st_mtime - launched, 2)
    REPORT["kiosk_process_s"] = round(wall, 2)
    shutil.copy2(shot, test_output / "bundle-kiosk.png")
    show(f"\n== kiosk from the bundle: first frame after {REPORT['kiosk_first_frame_s']} s "
          f"(process {REPORT['kiosk_process_s']} s)")
    assert wall < 60  # the target is < 5 s; shared CI machines stall, the number is reported


def test_kiosk_autostart_unit_installs_against_the_bundle(bundle, tmp_path):
    home = tmp_path / "home"
    runtime = tmp_path / "run"
    runtime.mkdir(mode=0o700)
    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home / ".config"),
           "XDG_RUNTIME_DIR": str(runtime)}
    out = subprocess.run([str(bundle / "deploy" / "linux" / "install-kiosk.sh"), "--no-systemctl"],
                         capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 0, out.stderr
    unit = home / ".config" / "systemd" / "user" / "robopatient-kiosk.service"
    text = unit.read_text()
    assert f'ExecStart="{bundle}/robopatient" kiosk --config "{bundle}/robopatient.toml"' in text
    assert "Restart=always" in text
    assert (home / ".config" / "autostart" / "robopatient-kiosk.desktop").is_file()
    if shutil.which("systemd-analyze"):
        verify = subprocess.run(["systemd-analyze", "--user", "verify", str(unit)], capture_output=True,
                                text=True, env=env, timeout=60)
        # verify exits 0 on unknown keys but names them; it exits 1 when ExecStart is not executable
        assert verify.returncode == 0 and not verify.stderr.strip(), verify.stderr
