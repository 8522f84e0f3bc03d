"""The kiosk's autostart units bring it back after any exit (a crash, a kill, or an exit 0 that a
participant caused), except the operator's deliberate maintenance stop."""

from __future__ import annotations

from pathlib import Path

LINUX = Path(__file__).resolve().parents[2] / "deploy" / "linux"


def test_kiosk_units_restart_after_any_exit_but_the_maintenance_stop():
    """An exit 0 mid-session (or any crash) brings the kiosk back; only the operator's deliberate
    stop (the controller's MAINTENANCE_EXIT) and `systemctl stop` keep it down."""
    import configparser
    import re

    from robopatient.ui.study.controller import MAINTENANCE_EXIT
    unit = configparser.ConfigParser(strict=False, interpolation=None)
    unit.read_string((LINUX / "robopatient-kiosk.service").read_text())
    service = unit["Service"]
    assert service["Restart"] == "always"
    assert service["RestartPreventExitStatus"].split() == [str(MAINTENANCE_EXIT)]
    assert str(MAINTENANCE_EXIT) in service["SuccessExitStatus"].split()  # a stop is not a failure
    wrapper = (LINUX.parent / "windows" / "robopatient-kiosk.ps1").read_text()
    breaks = re.findall(r"if \(\$code -eq (\d+)\) \{ break \}", wrapper)
    assert breaks == [str(MAINTENANCE_EXIT)]
