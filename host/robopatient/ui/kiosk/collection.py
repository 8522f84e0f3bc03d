"""Python's cyclic garbage collection on the UI thread only, while a kiosk runs.

Left automatic, a collection runs in whichever thread happens to allocate: a worker (the xAPI
sender, the engine, the progress reader) can then free a Qt object while the UI thread deletes
widgets, and the two deadlock on Qt's and Python's locks (seen in the teaching kiosk's tests).
pyqtgraph's GarbageCollector is the field's remedy: automatic collection off, the same
generation thresholds checked on a UI-thread timer. Before it starts, what the kiosk built at
start-up (torch, the agent, the windows) is frozen out of collection: a full collection over
that heap took ~160 ms here, a UI block the automatic collector would also have made, now
~0 ms.
"""

from __future__ import annotations

import gc

from pyqtgraph.util.garbage_collector import GarbageCollector

INTERVAL_S = 1.0  # how often the UI thread checks the thresholds; garbage waits at most this long

_collector: GarbageCollector | None = None


def start() -> None:
    """From now on collect on the UI thread (call it there, with the application running)."""
    global _collector
    if _collector is not None:
        return
    gc.collect()
    gc.freeze()
    _collector = GarbageCollector(interval=INTERVAL_S)


def stop() -> None:
    """Automatic collection again (the kiosk has ended; tests run on in the same process)."""
    global _collector
    if _collector is None:
        return
    _collector.timer.stop()
    _collector = None
    gc.unfreeze()
    gc.enable()


def running() -> bool:
    return _collector is not None
