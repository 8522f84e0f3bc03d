"""PlatformIO's runner for the core's host tests (`pio test -e native`).

The tests use a tiny harness (firmware/test/test_core/check.h) that prints one line per test:
``PASS name``, ``FAIL name: file:line: what``, then ``SUMMARY n tests, m failed``. This runner
turns those lines into PlatformIO test cases, and generates the golden-vector include
(vectors.inc) from tests/vectors/protocol.json into the build directory, as `make test` does.
"""

from __future__ import annotations

import importlib.util
import os
import re

from platformio.public import TestCase, TestRunnerBase, TestStatus

LINE = re.compile(r"^(PASS|FAIL) (\w+)(?:: (.*))?$")


def _generator():
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "gen_vectors.py")
    spec = importlib.util.spec_from_file_location("rp_gen_vectors", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def parse_line(line: str) -> TestCase | None:
    """A PASS/FAIL line of the harness as a TestCase; None for any other line."""
    m = LINE.match(line.strip())
    if not m:
        return None
    passed = m.group(1) == "PASS"
    return TestCase(name=m.group(2), status=TestStatus.PASSED if passed else TestStatus.FAILED,
                    message=None if passed else m.group(3))


class CustomTestRunner(TestRunnerBase):
    def configure_build_env(self, env):
        from pathlib import Path

        project = Path(env.subst("$PROJECT_DIR"))
        out = Path(env.subst("$BUILD_DIR")) / "vectors"
        _generator().generate(project / "tests" / "vectors" / "protocol.json", out / "vectors.inc")
        env.Append(CPPPATH=[str(out)])
        return env

    def on_testing_line_output(self, line):
        if self.options.verbose:
            print(line, end="")
        case = parse_line(line)
        if case is not None:
            self.test_suite.add_case(case)
        if line.startswith("SUMMARY"):
            self.test_suite.on_finish()
