"""A non-editable install carries its data: the built wheel holds every file of robopatient/data
(the default voices, and the teaching cases), and `selftest` run from a fresh virtualenv with that
wheel installed passes, with the voices read from the installed package.

Slow (a fresh virtualenv gets numpy, torch, PySide6... from the local wheel cache: ~2 min).
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "host" / "robopatient" / "data"

pytestmark = pytest.mark.packaging


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # No build isolation: the project's own setuptools builds it, with no index needed.
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                          "-w", str(out), str(REPO)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    (whl,) = out.glob("robopatient-*.whl")
    return whl


def test_the_wheel_holds_every_data_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    data = sorted(p.relative_to(DATA.parent.parent).as_posix() for p in DATA.rglob("*") if p.is_file())
    assert any(n.startswith("robopatient/data/voices/") and n.endswith(".wav") for n in data)
    missing = [n for n in data if n not in names]
    assert not missing, f"not in the wheel: {missing}"


def test_selftest_passes_from_a_fresh_venv_with_the_voices_of_the_installed_package(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py, exe = venv / "bin" / "python", venv / "bin" / "robopatient"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    # The dependencies come from the local wheel cache and index (pip.conf); torch from /opt/wheels.
    install = subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel)], env=env,
                             capture_output=True, text=True, timeout=1200)
    assert install.returncode == 0, install.stdout[-2000:] + install.stderr[-3000:]
    work = tmp_path / "elsewhere"  # not the repository: nothing can come from the source tree
    work.mkdir()
    out = subprocess.run([str(exe), "selftest", "--source", "emulator", "--audio", "none",
                          "--display", "offscreen", "--data-dir", str(work)], cwd=work, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "FAIL" not in out.stdout
    site = subprocess.run([str(py), "-c", "import robopatient, sys; print(robopatient.__file__)"], env=env,
                          cwd=work, capture_output=True, text=True, timeout=120).stdout.strip()
    installed = Path(site).parent
    assert venv in installed.parents and REPO not in installed.parents
    # The audio check names the bank's folder: the installed package's data/voices.
    assert f"({installed / 'data' / 'voices'})" in out.stdout, out.stdout
