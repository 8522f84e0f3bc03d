"""A short `bench soak`: the kiosk engine on the 1 kHz emulator with dropped and corrupted frames
and unplugs loses no frame outside the injected faults and no trial (the 20-minute run is not CI)."""

from __future__ import annotations

import json

import pytest


@pytest.mark.crash
def test_a_short_soak_loses_nothing_outside_the_injected_faults(faults, tmp_path):
    res = faults.robopatient("bench", "soak", "--minutes", "0.5", "--unplug-every", "10", "--unplug-s", "1",
                             "--drop", "2e-3", "--corrupt", "1e-3", "--out", tmp_path, "--json", timeout=180)
    assert res.returncode == 0, (res.stdout, res.stderr)
    r = json.loads(res.stdout)
    assert r["dropped_injected"] > 0 and r["corrupted_injected"] > 0 and r["unplugs"] >= 2
    assert r["seq_gaps"] == r["dropped_injected"] + r["corrupted_injected"]
    assert r["frames_lost_outside_faults"] == 0 and r["trials_lost"] == 0
    assert r["reconnects"] >= r["unplugs"] and r["trials_reported"] >= 2
    assert r["frames"] > 15_000  # 1 kHz for most of 30 s
