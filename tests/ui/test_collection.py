"""While a kiosk runs, Python's cyclic garbage collection happens on the UI thread only: a worker
that frees a Qt object while the UI thread deletes widgets deadlocks the two."""

from __future__ import annotations

import gc
import threading
import weakref

from robopatient.ui.kiosk import collection

from .test_teach_kiosk import teach  # noqa: F401  (the teaching kiosk fixture)


class Node:
    def __init__(self) -> None:
        self.me = self  # a cycle: only the cyclic collector can free it


def collections_by_thread(run) -> list[int]:
    seen: list[int] = []

    def note(phase, info):
        if phase == "start":
            seen.append(threading.get_ident())

    gc.callbacks.append(note)
    try:
        run()
    finally:
        gc.callbacks.remove(note)
    return seen


def allocate_cycles_in_a_worker() -> weakref.ref:
    box: list[weakref.ref] = []

    def work() -> None:
        first = Node()
        box.append(weakref.ref(first))
        del first
        for _ in range(50_000):  # far past generation 0's threshold (700)
            Node()

    t = threading.Thread(target=work)
    t.start()
    t.join()
    return box[0]


def test_a_running_kiosk_collects_on_the_ui_thread_only(qtbot, teach):  # noqa: F811
    c = teach()
    assert collection.running() and not gc.isenabled()
    ref: list[weakref.ref] = []
    in_worker = collections_by_thread(lambda: ref.append(allocate_cycles_in_a_worker()))
    assert in_worker == [], "a collection ran in the worker thread"
    assert ref[0]() is not None  # nothing collected it yet
    on_ui = collections_by_thread(lambda: qtbot.waitUntil(lambda: ref[0]() is None,
                                                          timeout=int(collection.INTERVAL_S * 5000)))
    assert on_ui and set(on_ui) == {threading.main_thread().ident}
    c.dispose()
    assert not collection.running() and gc.isenabled() and gc.get_freeze_count() == 0


def test_without_a_kiosk_collection_is_automatic():
    assert not collection.running() and gc.isenabled()
    in_worker = collections_by_thread(allocate_cycles_in_a_worker)
    assert in_worker  # the control: left automatic, the worker does collect
