"""`robopatient config`: every setting with its default, allowed range and meaning; or check a file.

    robopatient config --show                  # the defaults, as a commented TOML file
    robopatient config --show --config my.toml # the values a file gives (checked first)
    robopatient config --config my.toml        # only check the file: exit 2 with the key if it is wrong

The listing is itself a valid TOML file (`robopatient config --show > robopatient.toml` is a
starting point that changes nothing); each key's comment gives its unit, range and meaning, read
from the `setting(...)` declarations in robopatient/config/schema.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import typing
from typing import Any

from robopatient.config import Config, ConfigError, allowed_text, load_config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--show", action="store_true", help="print every key: value, unit, range, meaning")
    parser.add_argument("--config", help="TOML config file to check (and, with --show, to list)")


def _toml_value(value: Any) -> str:
    # Hand-written because no TOML writer puts a comment on each key without a new dependency
    # (tomli_w writes no comments); the values here are only strings, numbers, lists and tables.
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string uses the same escapes
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML form for {value!r}")


def describe_lines(section: Any, prefix: str = "") -> list[str]:
    """The commented TOML listing of `section` (a config dataclass instance) and its sub-sections."""
    hints = typing.get_type_hints(type(section))
    lines: list[str] = []
    tables = []
    for f in dataclasses.fields(section):
        value, meta = getattr(section, f.name), f.metadata
        if dataclasses.is_dataclass(hints[f.name]):
            tables.append((f, value))  # TOML: a table's own keys come before its sub-tables
            continue
        unit = f" [{meta['unit']}]" if meta.get("unit") else ""
        allowed = allowed_text(hints[f.name], meta)
        lines.append(f"{f.name} = {_toml_value(value)}  # {meta.get('help', '?')}{unit} ({allowed})")
    for f, value in tables:
        key = f"{prefix}.{f.name}" if prefix else f.name
        lines += ["", f"[{key}]  # {f.metadata.get('help', '')}", *describe_lines(value, key)]
    return lines


def run(args: argparse.Namespace) -> int:
    if not (args.show or args.config):
        print("robopatient config: use --show (every key) and/or --config FILE (check a file)", file=sys.stderr)
        return 2
    try:
        config = load_config(args.config) if args.config else Config()
    except ConfigError as exc:
        print(f"robopatient config: {exc}", file=sys.stderr)
        return 2
    if args.show:
        print("\n".join(describe_lines(config)).lstrip("\n"))
    else:
        print(f"robopatient config: {args.config} is valid")
    return 0
