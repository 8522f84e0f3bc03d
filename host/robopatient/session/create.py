"""Creating a session (its folder, plan, seeded agents and metadata) and resuming one from its folder.

`new_session` writes session.json (who, what software, which seeds, source and calibration,
audio, the plan and the whole config) and the first checkpoint; `resume_session` rebuilds the
engine from session.json and the last committed checkpoint (see logs.recover).
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import platform
import sys
import zlib
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import __version__
from robopatient.clock import Clock
from robopatient.config import Config, ConfigError, check_config, config_from_dict, config_to_dict
from robopatient.learning import StopRule
from robopatient.session import logs
from robopatient.session.engine import SessionEngine, default_agent_factory
from robopatient.session.logs import ResumePoint, SessionLog, recover
from robopatient.session.schedule import (
    STREAM_AGENT,
    PlannedTrial,
    build_plan,
    derive_seed,
    participant_number,
    session_entropy,
)
from robopatient.session.seams import AgentFactory, SessionPipeline, SessionPlayer
from robopatient.signal import make_pipeline
from robopatient.sources.base import Source

# Once, at import (the kiosk imports this before its windows open): the first call runs `uname -p`
# in a child process, and forking a process as large as the kiosk holds the interpreter for 100 ms or more.
PLATFORM = platform.platform()


def _software() -> dict[str, str]:
    out = {"robopatient": __version__, "python": sys.version.split()[0], "numpy": np.__version__,
           "platform": PLATFORM}
    for name in ("torch", "scipy", "sounddevice"):
        mod = sys.modules.get(name)
        if mod is not None:
            out[name] = getattr(mod, "__version__", "?")
        elif name == "torch":  # not imported yet (agents are built on first use): its installed version
            try:
                out[name] = importlib.metadata.version(name)
            except importlib.metadata.PackageNotFoundError:
                pass
    return out


def _agent_class(agent: Any) -> str:
    return getattr(agent, "agent_class", type(agent).__name__)


def new_session(config: Config, source: Source, participant_id: str, *, data_dir: str | Path | None = None,
                player: SessionPlayer | None = None, clock: Clock | None = None,
                pipeline: SessionPipeline | None = None, agent_factory: AgentFactory | None = None,
                voices: list[str] | None = None, extra_meta: dict[str, Any] | None = None) -> SessionEngine:
    """Create the session folder and an engine ready to `start()` (the source already started)."""
    check_config(config)  # a configuration built or changed in code has not met the loader
    if not participant_id or not participant_id.strip():
        raise ConfigError("a participant id is needed (e.g. P7)")
    plan = build_plan(config.session, participant_id, voices)
    entropy = session_entropy(config.session, participant_id)
    factory = agent_factory or default_agent_factory
    order = list(dict.fromkeys(t.voice for t in plan))
    seeds = {v: derive_seed(entropy, STREAM_AGENT, zlib.crc32(v.encode("utf-8"))) for v in order}
    agents = {v: factory(config.learning, seeds[v]) for v in order}
    state = {"format": 2, "position": [0, 1], "completed": 0, "seeds": seeds,
             "agents": {v: a.state_dict() for v, a in agents.items()},
             "stop_rules": {v: StopRule.from_config(config.learning).state_dict() for v in order}}
    if pipeline is None:
        pipeline = make_pipeline(config, source)
    status = source.status()
    meta = {
        "schema": logs.SCHEMA, "participant": participant_id,
        "participant_number": participant_number(participant_id), "voices": order,
        "created": datetime.now().isoformat(timespec="seconds"), "software": _software(),
        "seeds": {"session": config.session.seed, "entropy": entropy, "agents": seeds},
        "agent": {"name": config.learning.agent, "class": _agent_class(next(iter(agents.values()))),
                  "prior": next(iter(agents.values())).prior_source},  # to reproduce its start
        "source": {"name": source.name, "info": status.info, "configured_rate_hz": status.configured_rate_hz,
                   "state": status.state.value},
        "calibration": pipeline.calibration.as_dict(), "audio": _audio_meta(player, config),
        "clock": "virtual" if (clock is not None and clock.virtual) else "real",
        "host": {"node": platform.node()},
        "plan": [t.to_dict() for t in plan], "config": config_to_dict(config),
        **(extra_meta or {}),
    }
    log = SessionLog.create(data_dir or config.session.data_dir, participant_id, meta, state)
    return SessionEngine(config, source, log, plan, (0, 1), state, participant_id=participant_id,
                         entropy=entropy, player=player, clock=clock, pipeline=pipeline,
                         agent_factory=factory)


def _audio_meta(player, config: Config) -> dict[str, Any]:
    if player is None:
        return {"backend": "none", "note": "silent player made by the engine"}
    return {"backend": getattr(player, "backend", "?"), "latency_s": getattr(player, "latency_s", None),
            "device": getattr(player, "device_name", config.audio.device), "voices": getattr(player, "voices", [])}


def load_session_config(meta: dict[str, Any]) -> Config:
    try:
        return config_from_dict(meta["config"])
    except ConfigError as exc:
        raise logs.SessionLogError("session.json", f"config: {exc}") from exc


def _resume_prior(config: Config, meta: dict[str, Any], state: dict[str, Any]) -> Config:
    """The agents continue from their checkpoints (which carry what the prior gave them), so the
    prior file is needed only for an agent not yet built when the session stopped (its state is
    None: it starts where a fresh one would), and then it must be the file the session started from."""
    if not config.learning.prior or all(s is not None for s in (state.get("agents") or {}).values()):
        return dataclasses.replace(config, learning=dataclasses.replace(config.learning, prior=""))
    from robopatient.learning.prior import PriorFileError, load_prior

    started = (meta.get("agent") or {}).get("prior") or {}
    try:
        digest = load_prior(config.learning.prior).sha256
    except PriorFileError as exc:
        raise ConfigError(f"learning.prior: the session started from this prior, needed to start "
                          f"its remaining agents: {exc}") from exc
    if started.get("sha256") and digest != started["sha256"]:
        raise ConfigError(f"learning.prior: {config.learning.prior} changed since the session started "
                          f"(sha256 {digest[:12]}, was {str(started['sha256'])[:12]}); its remaining "
                          f"agents must start from the same prior")
    return config


def resume_session(folder: str | Path, source: Source, *, player: SessionPlayer | None = None,
                   clock: Clock | None = None, pipeline: SessionPipeline | None = None,
                   agent_factory: AgentFactory | None = None,
                   point: ResumePoint | None = None) -> SessionEngine:
    """An engine that continues the session in `folder` at its next trial (see logs.recover)."""
    point = point or recover(folder)
    meta = point.meta
    config = load_session_config(meta)
    config = _resume_prior(config, meta, point.state)
    plan = [PlannedTrial.from_dict(d) for d in meta["plan"]]
    participant = meta["participant"]
    log = SessionLog(folder, run=point.run)
    try:
        engine = SessionEngine(config, source, log, plan, point.next_position, point.state,
                               participant_id=participant, entropy=meta["seeds"]["entropy"], player=player,
                               clock=clock, pipeline=pipeline, agent_factory=agent_factory,
                               completed=int(point.state.get("completed", 0)))
        for agent in engine.agents.values():
            getattr(agent, "kind", None)  # builds a deferred agent: its saved state is loaded now
    except (KeyError, TypeError, ValueError, RuntimeError, AttributeError, IndexError) as exc:
        # a checkpoint that parsed but does not fit this session (a voice missing, a bad stop
        # rule, tensors of other shapes): refused before the session continues
        what = f"no entry {exc}" if isinstance(exc, KeyError) else str(exc)
        raise logs.SessionLogError(Path(folder) / point.checkpoint, f"the session cannot continue from it: "
                                                                    f"{what}") from exc
    if point.discarded:
        engine.event("discarded", engine.clock.now(), files=point.discarded)
    rebuilt = build_plan(config.session, participant, meta["voices"])
    if [t.to_dict() for t in rebuilt] != meta["plan"]:
        engine.event("warning", engine.clock.now(),
                     message="this software builds a different plan; the session keeps its own")
    return engine
