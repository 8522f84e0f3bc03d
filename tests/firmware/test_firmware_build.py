"""The firmware: core unit tests (g++ with sanitizers) and the AVR image (size budgets, no heap)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FIRMWARE = REPO / "firmware"
FLASH_BUDGET, RAM_BUDGET = 16384, 1024


def _make(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "-C", str(FIRMWARE), *args], capture_output=True, text=True, timeout=timeout)


def _need(*tools: str) -> None:
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        pytest.skip(f"missing tool: {', '.join(missing)} not installed (see scripts/apt-packages.txt)")


@pytest.mark.build
def test_core_unit_tests_pass_under_sanitizers():
    _need("make", "g++", "python3")
    run = _make("test")
    out = run.stdout + run.stderr
    summary = re.search(r"SUMMARY (\d+) tests, (\d+) failed", out)
    assert run.returncode == 0 and summary, out[-4000:]
    assert int(summary.group(2)) == 0, out[-4000:]
    assert int(summary.group(1)) >= 40
    # The binary that ran is instrumented by both sanitizers.
    syms = subprocess.run(["nm", str(FIRMWARE / "build/test/core_tests")], capture_output=True, text=True).stdout
    assert "__asan_init" in syms and "__ubsan_handle" in syms
    # Every registered test printed a PASS line (none silently skipped).
    assert len(re.findall(r"^PASS \w+$", out, re.M)) == int(summary.group(1))


@pytest.mark.build
def test_golden_vectors_reach_the_cpp_tests():
    _need("make", "g++", "python3")
    _make("test")
    inc = (FIRMWARE / "build/test/vectors.inc").read_text()
    import json
    vectors = json.loads((REPO / "tests/vectors/protocol.json").read_text())
    for v in vectors["valid"] + vectors["malformed"]:
        assert f'"{v["name"]}"' in inc


@pytest.fixture(scope="module")
def built_image() -> str:
    _need("make", "avr-gcc", "avr-size")
    if not (Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino")).is_dir():
        pytest.skip("missing tool: arduino-core-avr not installed (see scripts/apt-packages.txt)")
    run = _make()
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    return run.stdout


def _sizes(text: str) -> tuple[int, int]:
    m = re.search(r"flash (\d+) bytes.*static RAM (\d+) bytes", text)
    assert m, text
    return int(m.group(1)), int(m.group(2))


def test_image_builds_within_budgets(built_image):
    flash, ram = _sizes(built_image)
    assert (FIRMWARE / "build/robopatient.elf").is_file()
    hex_lines = (FIRMWARE / "build/robopatient.hex").read_text().splitlines()
    assert hex_lines[0].startswith(":") and hex_lines[-1] == ":00000001FF"
    assert 2000 < flash <= FLASH_BUDGET
    assert 200 < ram <= RAM_BUDGET


def test_sizes_match_the_elf(built_image):
    # The printed numbers are the ELF's sections, not a stale file.
    flash, ram = _sizes(built_image)
    out = subprocess.run(["avr-size", "-A", str(FIRMWARE / "build/robopatient.elf")],
                         capture_output=True, text=True, check=True).stdout
    sec = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\w+)\s+(\d+)", out, re.M)}
    assert flash == sec[".text"] + sec.get(".data", 0)
    assert ram == sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".noinit", 0)


def test_image_uses_no_heap_string_or_hardwareserial(built_image):
    out = subprocess.run(["avr-nm", "-C", str(FIRMWARE / "build/robopatient.elf")],
                         capture_output=True, text=True, check=True).stdout
    names = {line.split(None, 2)[-1] for line in out.splitlines() if line.strip()}
    assert not names & {"malloc", "free", "realloc", "__brkval"}
    assert not [n for n in names if n.startswith(("String::", "HardwareSerial", "operator new"))]
    # The parts that must be there: our UART and DOUT-edge ISRs, the watchdog-safe start-up.
    assert {"__vector_18", "__vector_19", "__vector_5", "capture_reset_cause"} <= names


@pytest.mark.build
def test_uno_image_builds_too(built_image):
    _need("avr-gcc")
    run = _make("BOARD=uno")
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    flash, ram = _sizes(run.stdout)
    assert flash <= FLASH_BUDGET and ram <= RAM_BUDGET
    assert (FIRMWARE / "build/uno/robopatient.elf").is_file()


def test_unknown_board_is_refused():
    _need("make")
    run = _make("BOARD=mega2560", "print-config")
    assert run.returncode != 0
    assert "BOARD must be nanoatmega328 or uno" in run.stderr
