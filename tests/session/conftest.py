"""Shared helpers for the session tests: short protocols and a virtual-clock session runner."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import pytest

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source


def short_config(agent: str = "thompson", **session) -> Config:
    """The study's protocol made short: fewer trials, short breaks (timings otherwise the study's)."""
    base = Config()
    values = dict(familiarisation_trials=2, trials_per_voice=6, block_size=3, break_after_trial=3,
                  break_s=4.0, voice_break_s=6.0)
    values.update(session)
    return dataclasses.replace(base, session=dataclasses.replace(base.session, **values),
                               learning=dataclasses.replace(base.learning, agent=agent))


def virtual_session(config: Config, out: Path, participant: str = "P1", participants=("parametric",),
                    voices=None, listener=None):
    """(engine, source, autopilot) of a new autopilot session on a virtual clock (not run yet)."""
    from robopatient.session.autopilot import Autopilot, load_participants
    from robopatient.session.create import new_session
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    engine = new_session(config, source, participant, data_dir=out, clock=clock, voices=voices)
    if listener is not None:
        engine.add_listener(listener)
    pilot = Autopilot(engine, source, load_participants(list(participants))) if participants else None
    return engine, source, pilot


@pytest.fixture(scope="session")
def study_participants(request) -> Path | None:
    """../shared/data/participants, or None (then the tests use parametric participants)."""
    try:
        return request.getfixturevalue("participants_dir")
    except pytest.skip.Exception:
        return None


@pytest.fixture(scope="session")
def helpers():
    """This module (tests cannot import a sibling module with --import-mode=importlib)."""
    return sys.modules[__name__]
