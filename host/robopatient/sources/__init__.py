"""Force sources behind one interface (`Source`): serial board, NI-DAQ, emulator, replay.

    source = open_source(config, "emulator")      # or "serial" (port=...), "nidaq", "replay" (path=...)
    pipeline = signal.make_pipeline(config, source)   # the pipeline with the source's conversion
    source.start()
    raw = source.read(timeout=0.1)                # RawBlock or None; link state in source.status()
    force = pipeline.process(raw)                 # signal.ForceBlock
"""

from __future__ import annotations

from robopatient.blocks import LinkEvent, LinkState, RawBlock, SourceStatus, Units
from robopatient.clock import Clock
from robopatient.config import Config
from robopatient.errors import RobopatientError
from robopatient.sources.base import Source, SourceUnavailable

SOURCE_NAMES = ("serial", "nidaq", "emulator", "replay")
# What `--path` takes, the same for every command (sources.replay.trace_files reads each form).
REPLAY_PATH_HELP = ("replay: a trace file (a T<n> S<k>.txt trace, a per-cell trace, a session or exam samples file), "
                    "a folder of T<n> S<k>.txt traces, or an exam or session folder (its samples)")


def open_source(config: Config, name: str | None = None, *, port: str | None = None,
                path: str | None = None, profile=None, clock: Clock | None = None) -> Source:
    """A configured, not yet started source."""
    name = name or config.acquisition.source
    acq = config.acquisition
    if name == "serial":
        from robopatient.sources.serial_source import SerialSource
        return SerialSource(acq.serial, port=port)
    if name == "nidaq":
        from robopatient.sources.nidaq import NidaqSource
        return NidaqSource(acq.nidaq)
    if name == "emulator":
        from robopatient.sources.emulator.source import EmulatorSource
        return EmulatorSource(acq.emulator, profile=profile, clock=clock)
    if name == "replay":
        from robopatient.sources.replay import ReplaySource
        if not path:
            raise RobopatientError("the replay source needs a trace file or folder (--path)")
        return ReplaySource(path, speed=acq.replay.speed)
    raise RobopatientError(f"unknown source {name!r}; expected one of {', '.join(SOURCE_NAMES)}")


def ensure_open(source: Source) -> None:
    """Raise SourceUnavailable unless `source` (started) is connected.

    For one-shot commands (monitor, session run/resume): a port that is absent, busy or refused
    is an error to report, not a reason to wait. The kiosk does not call this: it keeps
    retrying and shows the same message on the operator window."""
    status = source.status()
    if status.state in (LinkState.CONNECTING, LinkState.DISCONNECTED):
        # The status line says when the next try is; a one-shot command does not retry.
        message = (status.message or f"{status.name}: not connected").split("; retrying")[0]
        raise SourceUnavailable(message)


__all__ = ["LinkEvent", "LinkState", "RawBlock", "Source", "SourceStatus", "Units", "SOURCE_NAMES",
           "REPLAY_PATH_HELP", "open_source", "ensure_open", "SourceUnavailable"]
