"""The one state-machine pattern: a table of (source state, event, target state) rows.

The study protocol (`session.machine`), the exam (`teaching.machine`) and the trainee screens
(`ui.teach.flow`) each declare their states and events as enums and their transitions as a
`Table`. A row's target is one state, or a `Choice` of states when what happened decides (e.g.
after a commit: the next trial, a break, a pause or the end); the machine's handler picks one of
them and `Table.check` refuses any other. The table is checked when it is built, i.e. when its
module loads: every state can be reached from the initial one, every state that is not final has
a way out, and no (state, event) pair has two rows. What a transition does besides changing state
(writing, playing, showing) stays with the machine that owns the table.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Generic, Iterable, TypeVar

S = TypeVar("S", bound=enum.Enum)
E = TypeVar("E", bound=enum.Enum)


class TableError(ValueError):
    """A transition table that cannot be right, or a machine that left it; the message names the
    states and the event."""


@dataclass(frozen=True)
class Choice(Generic[S]):
    """Several possible targets of one row, under a `name`: `rule` says, in words, which one is taken."""

    name: str
    rule: str
    targets: tuple[S, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", tuple(dict.fromkeys(self.targets)))  # each once, in order


@dataclass(frozen=True)
class Row(Generic[S, E]):
    source: S
    event: E
    target: S | Choice[S]

    @property
    def targets(self) -> tuple[S, ...]:
        return self.target.targets if isinstance(self.target, Choice) else (self.target,)


class Table(Generic[S, E]):
    """Rows (source, event, target) over the states of one enum, checked at construction."""

    def __init__(self, rows: Iterable[tuple[S, E, S | Choice[S]]], *, initial: S, final: Iterable[S] = ()):
        self.rows: tuple[Row[S, E], ...] = tuple(Row(*r) for r in rows)
        self.initial = initial
        self.final = frozenset(final)
        self.states: tuple[S, ...] = tuple(type(initial))
        self._rows: dict[tuple[S, E], Row[S, E]] = {}
        for row in self.rows:
            if (row.source, row.event) in self._rows:
                raise TableError(f"{row.source.name} on {row.event.name}: two rows")
            self._rows[row.source, row.event] = row
        self._check()

    def _check(self) -> None:
        foreign = {s for r in self.rows for s in (r.source, *r.targets)} - set(self.states)
        if foreign:
            raise TableError(f"states of another enum: {', '.join(sorted(map(str, foreign)))}")
        reached, todo = {self.initial}, [self.initial]
        while todo:
            state = todo.pop()
            for row in self.rows:
                for target in row.targets:
                    if row.source is state and target not in reached:
                        reached.add(target)
                        todo.append(target)
        unreachable = [s.name for s in self.states if s not in reached]
        if unreachable:
            raise TableError(f"unreachable from {self.initial.name}: {', '.join(unreachable)}")
        stuck = [s.name for s in self.states
                 if s not in self.final and not any(t is not s for r in self.rows if r.source is s for t in r.targets)]
        if stuck:
            raise TableError(f"no way out of {', '.join(stuck)} (and not final)")

    def row(self, source: S, event: E) -> Row[S, E] | None:
        """The row of `event` in `source`; None: the event is not handled there."""
        return self._rows.get((source, event))

    def target(self, source: S, event: E) -> S | None:
        """Where `event` leads from `source` (a row with one target); None: not handled there."""
        row = self._rows.get((source, event))
        if row is None:
            return None
        if isinstance(row.target, Choice):
            raise TableError(f"{source.name} on {event.name}: a choice ({row.target.name}), not one target")
        return row.target

    def check(self, source: S, event: E, target: S) -> None:
        """Refuse a transition the table does not have (a machine's bug, never the user's)."""
        row = self._rows.get((source, event))
        if row is None or target not in row.targets:
            raise TableError(f"{source.name} on {event.name} -> {target.name} is not in the table")

    def markdown(self) -> str:
        """The table as docs/architecture.md shows it: rows with the same event and target share a
        line (their sources in the table's order; "(stays)": the state does not change), and each
        choice's rule follows the table."""
        groups: dict[tuple[E, S | Choice[S] | None], list[S]] = {}  # target None: stays
        for r in self.rows:
            groups.setdefault((r.event, None if r.target is r.source else r.target), []).append(r.source)
        lines = ["| from | event | to |", "|---|---|---|"]
        choices: dict[str, Choice[S]] = {}
        for (event, target), sources in groups.items():
            if isinstance(target, Choice):
                choices[target.name] = target
                to = f"{target.name}: {', '.join(t.name for t in target.targets)}"
            else:
                to = "(stays)" if target is None else target.name
            lines.append(f"| {', '.join(s.name for s in sources)} | {event.name} | {to} |")
        lines += [""] + [f"- {c.name}: {c.rule}." for c in choices.values()] if choices else []
        return "\n".join(lines) + "\n"
