"""The fault suite: each fault driven through the public commands, checking what the user sees
(exit status, message) and what is on disk afterwards. docs/reliability.md lists every fault
with the test here that proves it (test_fault_table.py checks the list)."""

from __future__ import annotations

import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")  # the hostile-keys test opens real windows

import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import types  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

SHORT = """[session]
voices = ["male"]
familiarisation_trials = 0
trials_per_voice = 5
break_after_trial = 0
[learning]
agent = "thompson"
"""


def robopatient(*args: str, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    """`robopatient ARGS` in a new process, as a user types it."""
    return subprocess.run([sys.executable, "-m", "robopatient", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, **kw)


def run_fast(config: Path, out: Path, *extra: str) -> tuple[subprocess.CompletedProcess, Path | None]:
    res = robopatient("session", "run", "--config", config, "--autopilot", "parametric", "--participant",
                      "P1", "--fast", "--quiet", "--out", out, *extra)
    first = res.stdout.splitlines()[0] if res.stdout else ""
    return res, (Path(first.split(" ", 1)[1]) if first.startswith("SESSION ") else None)


def tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def short_config(tmp_path) -> Path:
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    return p


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished 5-trial session folder (copy it before damaging it: `session_copy`)."""
    tmp = tmp_path_factory.mktemp("finished")
    config = tmp / "short.toml"
    config.write_text(SHORT)
    res, folder = run_fast(config, tmp / "data")
    assert res.returncode == 0 and folder is not None, res.stderr
    return folder


@pytest.fixture
def small_fs(tmp_path):
    """A 4 MB ext4 filesystem on a loop mount (needs root, as on CI), for a disk that fills up."""
    image, mount = tmp_path / "fs.img", tmp_path / "mnt"
    mount.mkdir()
    with open(image, "wb") as f:
        f.truncate(4 << 20)
    made = subprocess.run(["mkfs.ext4", "-q", "-F", "-m", "0", str(image)], capture_output=True)
    mounted = made.returncode == 0 and subprocess.run(
        ["mount", "-o", "loop", str(image), str(mount)], capture_output=True).returncode == 0
    if not mounted:
        if os.environ.get("CI") == "true":
            pytest.fail("CI must be able to loop-mount a small filesystem (root, loop devices)")
        pytest.skip("no loop mount here (not root?); tests/faults/test_disk_full.py's ENOSPC injection "
                    "covers the write path")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)


@pytest.fixture
def session_copy(finished, tmp_path) -> Path:
    return Path(shutil.copytree(finished, tmp_path / finished.name))


@pytest.fixture(scope="session")
def faults():
    """Helpers of this suite (a test module cannot import a sibling with --import-mode=importlib)."""
    return types.SimpleNamespace(robopatient=robopatient, run_fast=run_fast, tree=tree, SHORT=SHORT)


def _simboard_fixtures():
    """The simulated board's fixtures (tests/simboard/conftest.py), shared with this suite."""
    import importlib.util
    path = Path(__file__).resolve().parents[1] / "simboard" / "conftest.py"
    spec = importlib.util.spec_from_file_location("robopatient_tests_simboard_fixtures", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.sim_binaries, module.sim_board


sim_binaries, sim_board = _simboard_fixtures()
