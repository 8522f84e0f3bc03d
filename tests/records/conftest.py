"""LSL stays on this machine in these tests: liblsl reads tests/records/lsl_api.cfg (machine resolve
scope, known peer 127.0.0.1, IPv6 off) through LSLAPICFG, set before pylsl is first imported."""

from __future__ import annotations

import os
from pathlib import Path

os.environ["LSLAPICFG"] = str(Path(__file__).with_name("lsl_api.cfg"))
