"""The files that ship beside the bundle: the default config and the kiosk autostart recipes."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from robopatient.config import Config, load_config

REPO = Path(__file__).resolve().parents[2]
LINUX = REPO / "deploy" / "linux"


def test_shipped_config_is_valid_and_equals_the_defaults():
    # It documents the defaults; if a default changes in the config schema this must follow.
    assert load_config(REPO / "packaging" / "robopatient.toml") == Config()


@pytest.mark.skipif(shutil.which("desktop-file-validate") is None and not os.environ.get("CI"),
                    reason="desktop-file-utils is not installed (scripts/apt-packages.txt)")
def test_autostart_entry_is_a_valid_desktop_file():
    out = subprocess.run(["desktop-file-validate", str(LINUX / "robopatient-kiosk.desktop")],
                         capture_output=True, text=True)
    assert out.returncode == 0 and not out.stdout.strip(), out.stdout + out.stderr


def _fake_bundle(root: Path) -> Path:
    """A folder laid out like the bundle: the installer only needs an executable and a config."""
    bundle = root / "bundle with space"
    shutil.copytree(LINUX, bundle / "deploy" / "linux")
    exe = bundle / "robopatient"
    exe.write_text("#!/bin/sh\nexit 0\n")
    exe.chmod(0o755)
    (bundle / "robopatient.toml").write_text("")
    return bundle


def _install(bundle: Path, home: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home / ".config")}
    return subprocess.run([str(bundle / "deploy" / "linux" / "install-kiosk.sh"), *args],
                          capture_output=True, text=True, env=env, timeout=30)


def test_installer_writes_unit_and_entry_and_removes_them(tmp_path):
    bundle, home = _fake_bundle(tmp_path), tmp_path / "home"
    out = _install(bundle, home, "--no-systemctl")
    assert out.returncode == 0, out.stderr
    unit = home / ".config" / "systemd" / "user" / "robopatient-kiosk.service"
    entry = home / ".config" / "autostart" / "robopatient-kiosk.desktop"
    text = unit.read_text()
    assert f'ExecStart="{bundle}/robopatient" kiosk --config "{bundle}/robopatient.toml"' in text
    assert "@BUNDLE@" not in text and "@CONFIG@" not in text
    assert "Restart=always" in text and "journalctl" in out.stdout
    assert entry.read_text() == (LINUX / "robopatient-kiosk.desktop").read_text()
    out = _install(bundle, home, "--remove", "--no-systemctl")
    assert out.returncode == 0 and not unit.exists() and not entry.exists()


def test_installer_refuses_a_folder_without_the_executable(tmp_path):
    bundle = _fake_bundle(tmp_path)
    (bundle / "robopatient").unlink()
    out = _install(bundle, tmp_path / "home", "--no-systemctl")
    assert out.returncode == 1 and "no robopatient executable" in out.stderr
    assert not (tmp_path / "home" / ".config" / "systemd").exists()


def test_installer_refuses_a_missing_config(tmp_path):
    bundle = _fake_bundle(tmp_path)
    out = _install(bundle, tmp_path / "home", "--no-systemctl", "--config", str(tmp_path / "nope.toml"))
    assert out.returncode == 1 and "not found" in out.stderr


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed")
def test_installed_unit_passes_systemd_verify(tmp_path):
    bundle, home = _fake_bundle(tmp_path), tmp_path / "home"
    assert _install(bundle, home, "--no-systemctl").returncode == 0
    runtime = tmp_path / "run"
    runtime.mkdir(mode=0o700)
    unit = home / ".config" / "systemd" / "user" / "robopatient-kiosk.service"
    env = {**os.environ, "HOME": str(home), "XDG_RUNTIME_DIR": str(runtime)}
    out = subprocess.run(["systemd-analyze", "--user", "verify", str(unit)], capture_output=True, text=True,
                         env=env, timeout=60)
    # verify exits 0 on unknown keys but names them on stderr; it exits 1 on a missing ExecStart
    assert out.returncode == 0 and not out.stderr.strip(), out.stderr


def test_teaching_kiosk_config_opens_the_teaching_mode():
    cfg = load_config(REPO / "deploy" / "teaching-kiosk.toml")
    assert cfg.kiosk.mode == "teach" and cfg.teaching.case == "appendicitis"


def test_installer_autostarts_the_teaching_kiosk_with_its_config(tmp_path):
    bundle, home = _fake_bundle(tmp_path), tmp_path / "home"
    shutil.copy2(REPO / "deploy" / "teaching-kiosk.toml", bundle / "deploy" / "teaching-kiosk.toml")
    out = _install(bundle, home, "--config", str(bundle / "deploy" / "teaching-kiosk.toml"), "--no-systemctl")
    assert out.returncode == 0, out.stderr
    text = (home / ".config" / "systemd" / "user" / "robopatient-kiosk.service").read_text()
    assert f'kiosk --config "{bundle}/deploy/teaching-kiosk.toml"' in text
