"""A new exam: its folder (after marking the exams interrupted earlier in the same data folder)
and an engine ready to `start()`."""

from __future__ import annotations

import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import __version__
from robopatient.clock import Clock
from robopatient.config import Config, check_config, config_to_dict
from robopatient.errors import RobopatientError
from robopatient.sources.base import Source
from robopatient.teaching.cases import Case
from robopatient.teaching.engine import ExamEngine, exam_voice
from robopatient.teaching.exam_log import ExamLog, recover_exams
from robopatient.teaching.voice_profile import ProfileError, VoiceProfile, profile_for

# Once, at import (the kiosk imports this before its windows open): the first call runs `uname -p`
# in a child process, and forking a process as large as the kiosk holds the interpreter for 100 ms or more.
PLATFORM = platform.platform()


def _software() -> dict[str, str]:
    return {"robopatient": __version__, "python": sys.version.split()[0], "numpy": np.__version__,
            "platform": PLATFORM}


def new_exam(config: Config, source: Source, case: Case, *, player=None, mode: str | None = None,
             trainee_id: str = "", data_dir: str | Path | None = None, clock: Clock | None = None,
             pipeline=None, profile: VoiceProfile | None = None, extra_meta: dict[str, Any] | None = None
             ) -> ExamEngine:
    """Create the exam folder (marking exams interrupted earlier in the same data folder) and an
    engine ready to `start()` (the source already started)."""
    mode = mode or config.teaching.mode
    if mode not in ("practice", "assessment"):
        raise RobopatientError(f"mode {mode!r}: use 'practice' or 'assessment'")
    # Everything that can be refused is checked before the exam folder exists.
    check_config(config)  # a configuration built or changed in code has not met the loader
    if player is not None:
        profile = profile or profile_for(exam_voice(config, player), config.teaching.profiles)
        n_tracks = len(player.bank.tracks(profile.voice))
        for level, track in profile.tracks.items():  # else the engine fails after the folder exists
            if not 0 <= track < n_tracks:
                raise ProfileError(config.teaching.profiles.get(profile.voice) or profile.source,
                                   f"tracks.{level}: track {track} is outside 0..{n_tracks - 1}, "
                                   f"the tracks of voice {profile.voice!r}")
    data_dir = Path(data_dir or config.teaching.data_dir)
    skipped: list[str] = []
    recovered = recover_exams(data_dir, skipped)
    status = source.status()
    meta = {"trainee": trainee_id, "mode": mode, "case": case.to_dict(), "software": _software(),
            "source": {"name": source.name, "info": status.info, "state": status.state.value},
            "clock": "virtual" if (clock is not None and clock.virtual) else "real",
            "host": {"node": platform.node()}, "config": config_to_dict(config), **(extra_meta or {})}
    log = ExamLog.create(data_dir, trainee_id, case.name, meta)
    try:
        engine = ExamEngine(config, source, case, log, player=player, mode=mode, trainee_id=trainee_id,
                            clock=clock, pipeline=pipeline, profile=profile)
    except Exception as exc:
        log.mark_interrupted(f"the exam could not start: {exc}")
        raise
    engine.recovered, engine.skipped = recovered, skipped
    return engine
