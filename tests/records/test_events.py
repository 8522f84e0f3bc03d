"""The engines' event feed: drained oldest first, listeners called at once, a failing listener
reported (teaching) or raised (study)."""

from __future__ import annotations

import pytest

from robopatient.records.events import EventFeed


def test_drain_returns_events_oldest_first_and_empties_the_queue():
    feed: EventFeed[int] = EventFeed(maxlen=3)
    seen: list[int] = []
    feed.add_listener(seen.append)
    for i in range(5):
        feed.publish(i)
    assert seen == [0, 1, 2, 3, 4]  # listeners see everything
    assert feed.drain() == [2, 3, 4]  # the queue keeps the newest maxlen
    assert feed.drain() == []


def test_a_failing_listener_is_reported_when_asked_and_raised_otherwise():
    def broken(ev: int) -> None:
        raise RuntimeError("bug")

    errors: list[Exception] = []
    reported: EventFeed[int] = EventFeed(on_error=errors.append)
    later: list[int] = []
    reported.add_listener(broken)
    reported.add_listener(later.append)
    reported.publish(1)
    assert [str(e) for e in errors] == ["bug"] and later == [1]  # the next listener still ran

    strict: EventFeed[int] = EventFeed()
    strict.add_listener(broken)
    with pytest.raises(RuntimeError, match="bug"):
        strict.publish(1)
