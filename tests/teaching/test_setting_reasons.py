"""Every number a trainee is judged by gives its reason: each numeric [teaching] setting's help cites a
source or says it is a judgement call (what `config --show` and `teach cases --sources` print)."""

from __future__ import annotations

import dataclasses
import re

from robopatient.config import TeachingConfig

# Settings that judge nobody: drawing, simulation and bookkeeping.
NOT_JUDGING = {"debrief_points", "virtual_step_s", "seed", "max_duration_s"}
REASON = re.compile(r"judgement call|source|study|\b(19|20)\d\d\b|calibrat|et al|OSCE|McGee|Trowbridge", re.I)


def _numeric_settings(cls: type, prefix: str = "") -> list[tuple[str, str]]:
    found = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        if dataclasses.is_dataclass(default):
            found += _numeric_settings(type(default), prefix + f.name + ".")
        elif isinstance(default, (int, float, list)) and not isinstance(default, bool) and (
                not isinstance(default, list) or all(isinstance(v, (int, float)) for v in default)):
            found.append((prefix + f.name, f.metadata.get("help", "")))
    return found


def test_every_judging_number_in_teaching_cites_a_source_or_is_a_judgement_call():
    settings = [(name, text) for name, text in _numeric_settings(TeachingConfig)
                if name.split(".")[-1] not in NOT_JUDGING]
    assert len(settings) > 20  # the walk found the section's numbers
    missing = [name for name, text in settings if not REASON.search(text)]
    assert missing == [], f"[teaching] settings with no source and no 'judgement call': {missing}"
