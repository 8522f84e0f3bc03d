"""platformio.ini parses with PlatformIO's own reader and builds what firmware/Makefile builds."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FIRMWARE = REPO / "firmware"

ProjectConfig = pytest.importorskip("platformio.project.config").ProjectConfig

# What PlatformIO's board manifests (platform-atmelavr boards/*.json) say about our two boards;
# the Makefile must build each the same way.
BOARDS = {
    "nanoatmega328": {"mcu": "atmega328p", "f_cpu": "16000000L", "board_defines": "-DARDUINO_AVR_NANO",
                      "variant": "eightanaloginputs"},
    "uno": {"mcu": "atmega328p", "f_cpu": "16000000L", "board_defines": "-DARDUINO_AVR_UNO",
            "variant": "standard"},
}


@pytest.fixture(scope="module")
def config():
    cfg = ProjectConfig(str(REPO / "platformio.ini"))
    cfg.validate()
    return cfg


def _make_config(board: str) -> dict[str, str]:
    if shutil.which("make") is None:
        pytest.skip("missing tool: make not installed")
    out = subprocess.run(["make", "-s", "-C", str(FIRMWARE), f"BOARD={board}", "print-config"],
                         capture_output=True, text=True, check=True).stdout
    return dict(line.split("=", 1) for line in out.splitlines() if "=" in line)


def test_environments(config):
    assert set(config.envs()) == {"nanoatmega328", "uno", "native"}
    for env in ("nanoatmega328", "uno"):
        assert config.get(f"env:{env}", "platform") == "atmelavr"
        assert config.get(f"env:{env}", "framework") == ["arduino"]
        assert config.get(f"env:{env}", "board") == env
    assert config.get("env:native", "platform") == "native"
    assert config.get("env:native", "test_framework") == "custom"


def test_folders_are_inside_firmware(config):
    for option, folder in (("src_dir", "src"), ("lib_dir", "lib"), ("test_dir", "test")):
        assert Path(config.get("platformio", option)) == FIRMWARE / folder
        assert _make_config("nanoatmega328")[option] == folder


@pytest.mark.parametrize("board", sorted(BOARDS))
def test_same_sources_and_flags_as_the_makefile(config, board):
    make = _make_config(board)
    for key, value in BOARDS[board].items():
        assert make[key] == value, key
    # PlatformIO builds every source in src_dir and, through its library finder, the whole of
    # the library in lib_dir that the sketch includes.
    src_dir = Path(config.get("platformio", "src_dir"))
    lib_dir = Path(config.get("platformio", "lib_dir"))
    pio_sources = {p.relative_to(FIRMWARE).as_posix() for p in src_dir.rglob("*")
                   if p.suffix in (".c", ".cpp", ".S")}
    pio_sources |= {p.relative_to(FIRMWARE).as_posix() for p in lib_dir.rglob("*")
                    if p.suffix in (".c", ".cpp", ".S")}
    assert pio_sources == set(make["sources"].split())
    assert config.get(f"env:{board}", "build_flags") == make["project_flags"].split()


def test_native_env_builds_the_makefile_tests(config):
    make = _make_config("nanoatmega328")
    test_dir = Path(config.get("platformio", "test_dir"))
    suites = [d for d in test_dir.iterdir() if d.is_dir() and d.name.startswith("test_")]
    assert [d.name for d in suites] == ["test_core"]
    pio_tests = {p.relative_to(FIRMWARE).as_posix() for p in suites[0].rglob("*.cpp")}
    assert pio_tests == set(make["test_sources"].split())
    flags = " ".join(config.get("env:native", "build_flags"))
    assert make["project_flags"] in flags and "-Werror" in flags


def test_custom_runner_reads_the_harness_output():
    sys.path.insert(0, str(FIRMWARE / "test"))
    try:
        import test_custom_runner as runner
    finally:
        sys.path.pop(0)
    from platformio.public import TestStatus
    ok = runner.parse_line("PASS crc16_check_value\n")
    bad = runner.parse_line("FAIL cobs_round_trip: test_codec.cpp:12: d == 3 (2 != 3)\n")
    assert ok.name == "crc16_check_value" and ok.status == TestStatus.PASSED
    assert bad.status == TestStatus.FAILED and "2 != 3" in bad.message
    assert runner.parse_line("SUMMARY 3 tests, 0 failed") is None
    assert runner.parse_line("  vector diag: crc") is None
    # The generator it calls is the one make uses.
    gen = runner._generator()
    assert "kValidVectors" in gen.render({"protocol_version": 2, "valid": [], "malformed": []})
