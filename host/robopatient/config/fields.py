"""How a setting is declared: `setting(...)` and `section(...)` fields, the rule-breach record, the error.

Declarations (schema.py) use only this module; the loader (loader.py) reads what it records.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field
from typing import Any, NamedTuple

from robopatient.errors import RobopatientError


class ConfigError(RobopatientError):
    """An invalid configuration file or value; the message names the key."""


class Broken(NamedTuple):
    """A rule relating several keys, broken: the keys (relative to the section that checks them)
    and why the combination cannot work."""

    keys: tuple[str, ...]
    why: str


def setting(default: Any = dataclasses.MISSING, *, help: str, min: float | None = None,
            max: float | None = None, min_exclusive: bool = False, max_exclusive: bool = False,
            unit: str = "", length: int | tuple[int, ...] | None = None, min_length: int = 0,
            unique: bool = False, default_factory: Any = dataclasses.MISSING) -> Any:
    """A configuration field that describes itself: its meaning and allowed range.

    The loader checks every number (and every number in a list) against `min`/`max` once, a
    list's `length` (one allowed length or several), `min_length` and `unique`, and refuses NaN
    and infinity everywhere; `robopatient config --show` prints `help`, the default and the range.
    """
    meta = {"help": help, "min": min, "max": max, "min_exclusive": min_exclusive,
            "max_exclusive": max_exclusive, "unit": unit, "length": length, "min_length": min_length,
            "unique": unique}
    if default_factory is not dataclasses.MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def section(cls: Any, help: str = "", factory: Any = None) -> Any:
    """A nested section: a table of its own (its meaning: `help`, else the class's docstring)."""
    return field(default_factory=factory or cls, metadata={"help": help or (cls.__doc__ or "").split("\n")[0]})
