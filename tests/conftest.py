"""Shared fixtures: where ../shared is, and a folder for test artefacts (plots, screenshots).

No silent skips on CI: a test that needs a system tool (simavr, the AVR toolchain, jackd) skips
with a reason starting "missing tool:" on a dev machine; under CI=true the hook below turns that
skip into a failure, because CI installs every tool (scripts/apt-packages.txt) and must run them.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("ROBOPATIENT_SHARED", REPO.parent / "shared"))
TEST_OUTPUT = REPO / "test-output"
MISSING_TOOL = "missing tool:"


def _on_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


# A test with one of these markers is slow too: `pytest -m "not slow"` (the fast loop) leaves it out.
SLOW_KINDS = ("packaging", "build", "simboard", "jack", "crash", "realtime")

# Cases of parametrized tests that are slow (CI runs them; the fast loop keeps the other cases of
# each test, so every behaviour stays in it). Whole tests are marked where they are defined.
SLOW_CASES = {
    "tests/teaching/test_assessment.py::test_systematic_passes_and_careless_fails_every_case": (
        "appendicitis_cough", "appendicitis_guarding", "cholecystitis", "cystitis", "diverticulitis",
        "mesenteric_ischaemia", "pancreatitis", "peritonitis"),
    "tests/teaching/test_signs.py::test_every_case_plays_with_the_systematic_trainee": (
        "appendicitis_cough", "appendicitis_guarding", "cholecystitis", "cystitis", "diverticulitis",
        "mesenteric_ischaemia", "pancreatitis", "peritonitis"),
    "tests/teaching/test_cohort.py::test_the_simulated_exam_judges_a_trainee_as_the_kiosk_does": (
        "cholecystitis", "peritonitis"),
    "tests/faults/test_teaching_faults.py::test_bad_case_file_through_teach_run": (
        "text2-words2", "text3-words3", "text4-words4", "text5-words5"),
    "tests/faults/test_hostile_folders.py::test_a_checkpoint_that_does_not_fit_the_session_is_refused_naming_it": (
        "bad-stop-rule", "voice-missing"),
    "tests/faults/test_wire_and_ports.py::test_a_board_calibration_of_zero_or_nan_is_refused_and_forces_stay_finite": (
        "nan",),
    "tests/learning/test_ppo.py::test_seeded_runs_are_deterministic": ("interactive",),
    "tests/learning/test_ppo.py::test_checkpoint_and_resume_continue_exactly": (
        "interactive-discrete", "interactive-continuous"),
    "tests/audio/test_variants.py::test_preserve_formants_keeps_duration_and_formants": ("0.7", "1.1", "1.3"),
    "tests/audio/test_variants.py::test_preserve_formants_on_the_voices": ("male",),
    "tests/audio/test_measures.py::test_formants_of_a_steady_low_voice": ("100.0",),
}


def pytest_configure(config):
    # Workers of `-n 2` get a core each: one BLAS and torch thread per worker (the workers inherit
    # this), or their thread pools spin against each other (a formant test: 6 s alone, 45 s so).
    if getattr(config.option, "numprocesses", None):
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")


def pytest_collection_modifyitems(config, items):
    for item in items:
        name, _, case = item.nodeid.rstrip("]").partition("[")
        if any(item.get_closest_marker(kind) for kind in SLOW_KINDS) or case in SLOW_CASES.get(name, ()):
            item.add_marker(pytest.mark.slow)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if not (report.skipped and _on_ci() and call.excinfo is not None):
        return
    reason = str(getattr(call.excinfo.value, "msg", ""))
    if reason.startswith(MISSING_TOOL):
        report.outcome = "failed"
        report.longrepr = f"CI=true and a required tool is absent ({reason}); CI must run this test"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """../shared (read-only); tests that need the study data skip on a user's fresh clone."""
    if not (SHARED / "data").is_dir():
        pytest.skip(f"the shared study data is not at {SHARED} (set ROBOPATIENT_SHARED)")
    return SHARED


@pytest.fixture(scope="session")
def study_data(shared_dir: Path) -> Path:
    return shared_dir / "data" / "robopatient-ppo-2024"


@pytest.fixture(scope="session")
def participants_dir(shared_dir: Path) -> Path:
    return shared_dir / "data" / "participants"


@pytest.fixture(scope="session")
def test_output() -> Path:
    TEST_OUTPUT.mkdir(exist_ok=True)
    return TEST_OUTPUT


# `robopatient emulate` on a real pty, controlled through its stdin (see sources/emulator/cli_emulate.py).
class EmulatorProcess:
    def __init__(self, tmp_path: Path, *args: str):
        self.link = tmp_path / "board"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "robopatient", "emulate", "--link", str(self.link), *args],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        first = self.proc.stdout.readline()
        assert first.startswith("PTY /dev/"), first
        self.pty = first.split()[1]

    def send(self, line: str) -> str:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        while True:
            reply = self.proc.stdout.readline().strip()
            if not reply.startswith("PTY"):
                return reply

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.send("quit")
                self.proc.wait(timeout=3)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()


@pytest.fixture
def emulator(tmp_path):
    procs = []

    def start(*args: str) -> EmulatorProcess:
        p = EmulatorProcess(tmp_path, *args)
        procs.append(p)
        return p

    yield start
    for p in procs:
        p.close()
