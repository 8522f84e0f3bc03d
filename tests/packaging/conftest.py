"""Helpers for the self-test and bundle tests: a quick config, the CLI as a subprocess, a pty board."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from robopatient.config import Config

# Long enough for one DIAG report (1 s period) and a rate over ~80 samples; the default is 2.5 s.
QUICK_SOURCE_S = 1.4


@pytest.fixture
def quick_config() -> Config:
    config = Config()
    return dataclasses.replace(config, selftest=dataclasses.replace(config.selftest, source_s=QUICK_SOURCE_S))


@pytest.fixture
def quick_toml(tmp_path: Path) -> Path:
    path = tmp_path / "quick.toml"
    path.write_text(f"[selftest]\nsource_s = {QUICK_SOURCE_S}\n", encoding="utf-8")
    return path


def run_cli(*args: str, env: dict | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    """`robopatient ARGS` in a child process (this Python with -m robopatient)."""
    return subprocess.run([sys.executable, "-m", "robopatient", *args], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture
def selftest_json():
    """Run `robopatient selftest ARGS --json`; returns (exit code, {check name: result}, process)."""

    def run(*args: str, **kwargs) -> tuple[int, dict[str, dict], subprocess.CompletedProcess]:
        out = run_cli("selftest", *args, "--json", **kwargs)
        results = {r["name"]: r for r in json.loads(out.stdout)} if out.stdout.strip() else {}
        return out.returncode, results, out

    return run


