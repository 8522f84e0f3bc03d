"""Loading a configuration: TOML -> the frozen dataclasses of schema.py, every key checked once.

`load_config(path)` checks every key against the declarations: an unknown key, a wrong type, a
value outside a `Literal`, a non-finite number, a number outside its range or a list of the wrong
length fails with `ConfigError` naming the key and what is allowed; then every section's
`relations()` runs, and a broken rule fails naming the keys it relates.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, Literal

from robopatient.config.fields import ConfigError
from robopatient.config.schema import Config


def _check_number(value: Any, meta: Any, key: str) -> None:
    """Refuse non-finite numbers, and numbers outside the field's declared range."""
    if isinstance(value, list):
        for i, v in enumerate(value):
            _check_number(v, meta, f"{key}[{i}]")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    if value != value or value in (float("inf"), float("-inf")):
        raise ConfigError(f"{key}: {value!r} is not a finite number")
    lo, hi = meta.get("min"), meta.get("max")
    too_low = lo is not None and (value <= lo if meta.get("min_exclusive") else value < lo)
    too_high = hi is not None and (value >= hi if meta.get("max_exclusive") else value > hi)
    if too_low or too_high:
        raise ConfigError(f"{key}: {value!r} is out of range; allowed {_range_text(meta)}")


def _check_items(value: Any, meta: Any, key: str) -> None:
    """A list's (or table's) length, and distinct items where the field asks for them."""
    if not isinstance(value, (list, dict)):
        return
    allowed = meta.get("length")
    allowed = (allowed,) if isinstance(allowed, int) else allowed
    if (allowed and len(value) not in allowed) or len(value) < meta.get("min_length", 0):
        raise ConfigError(f"{key}: {value!r} has {len(value)} items; allowed {_length_text(meta)}")
    if meta.get("unique") and len({repr(v) for v in value}) != len(value):
        raise ConfigError(f"{key}: {value!r} repeats an item; the items must be distinct")


def _range_text(meta: Any) -> str:
    lo, hi = meta.get("min"), meta.get("max")
    left = "" if lo is None else (f"> {lo}" if meta.get("min_exclusive") else f">= {lo}")
    right = "" if hi is None else (f"< {hi}" if meta.get("max_exclusive") else f"<= {hi}")
    return " and ".join(t for t in (left, right) if t) or "any finite number"


def _length_text(meta: Any) -> str:
    allowed = meta.get("length")
    if allowed is not None:
        allowed = (allowed,) if isinstance(allowed, int) else allowed
        return " or ".join(str(n) for n in allowed) + " items"
    n = meta.get("min_length", 0)
    return f"at least {n} item{'' if n == 1 else 's'}"


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (list, dict):
        return str(tp).replace("typing.", "")
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(tp))
    return getattr(tp, "__name__", str(tp))


def allowed_text(tp: Any, meta: Any) -> str:
    """What a field accepts, in words: its choices or type, its range, its list length."""
    parts = [_describe(tp)]
    if meta.get("min") is not None or meta.get("max") is not None:
        parts.append(("items " if typing.get_origin(tp) is list else "") + _range_text(meta))
    if meta.get("length") is not None or meta.get("min_length"):
        parts.append(_length_text(meta))
    if meta.get("unique"):
        parts.append("distinct")
    return "; ".join(parts)


def _coerce(value: Any, tp: Any, key: str) -> Any:
    """Check `value` against the annotation `tp`; return it (ints accepted for floats)."""
    origin = typing.get_origin(tp)
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise ConfigError(f"{key}: {value!r} is not allowed; expected {_describe(tp)}")
        return value
    if origin is list:
        (item_tp,) = typing.get_args(tp)
        if not isinstance(value, list):
            raise ConfigError(f"{key}: expected a list ({_describe(tp)}), got {value!r}")
        return [_coerce(v, item_tp, f"{key}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        k_tp, v_tp = typing.get_args(tp)
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a table ({_describe(tp)}), got {value!r}")
        return {_coerce(k, k_tp, key): _coerce(v, v_tp, f"{key}.{k}") for k, v in value.items()}
    if origin in (typing.Union, types.UnionType):
        for option in typing.get_args(tp):
            try:
                return _coerce(value, option, key)
            except ConfigError:
                pass
        raise ConfigError(f"{key}: {value!r} is not allowed; expected {_describe(tp)}")
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if tp is type(None) and value is None:
        return None
    if isinstance(tp, type) and isinstance(value, tp) and not (tp is int and isinstance(value, bool)):
        return value
    raise ConfigError(f"{key}: expected {_describe(tp)}, got {value!r}")


def _build(cls: type, values: dict[str, Any], prefix: str = "", base: Any = None) -> Any:
    """`cls` from a TOML table: `base` (else the class's defaults) with the table's keys overridden,
    each checked against its type (ranges: `check_config`)."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    base = cls() if base is None else base
    kwargs = {}
    for key, value in values.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in fields:
            raise ConfigError(f"{full}: unknown key; allowed keys: {', '.join(fields)}")
        if dataclasses.is_dataclass(hints[key]):
            if not isinstance(value, dict):
                raise ConfigError(f"{full}: expected a table, got {type(value).__name__}")
            kwargs[key] = _build(hints[key], value, full, getattr(base, key))
            continue
        kwargs[key] = _coerce(value, hints[key], full)
    return dataclasses.replace(base, **kwargs)


def _check_values(section: Any, prefix: str) -> None:
    for f in dataclasses.fields(section):
        value, key = getattr(section, f.name), f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(value):
            _check_values(value, key)
        else:
            _check_number(value, f.metadata, key)
            _check_items(value, f.metadata, key)


def _check_relations(section: Any, prefix: str) -> None:
    # Sub-sections first: a section's rules may rely on its sub-sections being sound.
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if dataclasses.is_dataclass(value):
            _check_relations(value, f"{prefix}.{f.name}" if prefix else f.name)
    relations = getattr(section, "relations", None)
    for broken in relations() if relations else ():
        keys = ", ".join(f"{prefix}.{k}" if prefix else k for k in broken.keys)
        raise ConfigError(f"{keys}: {broken.why}")


def check_config(section: Any, prefix: str = "") -> None:
    """ConfigError naming the first value of `section` (a config dataclass, e.g. a whole `Config`)
    outside its field's declared range or length, else the keys of the first rule relating
    several keys that it breaks (the sections' `relations()`). The loader runs it on every file;
    code that builds or changes a configuration itself runs it before use (the session engine does)."""
    _check_values(section, prefix)
    _check_relations(section, prefix)


def config_from_dict(values: dict[str, Any]) -> Config:
    """A `Config` from plain data (a parsed TOML file, a session's saved configuration), checked."""
    config = _build(Config, values)
    check_config(config)
    return config


def load_config(path: str | Path | None = None) -> Config:
    """The defaults, overridden by the TOML file at `path` if given."""
    if path is None:
        return Config()
    from robopatient import files
    from robopatient.errors import InputError
    path = Path(path)
    try:  # a regular file within the size limit, UTF-8, nesting bounded
        text = files.read_text(path, "config")
    except InputError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.detail()}") from exc
    try:
        values = files.loads_toml(text, path)
    except InputError as exc:
        raise ConfigError(str(exc)) from exc
    try:
        return with_calibration(config_from_dict(values), path.parent)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


# The settings a `teach calibrate` file may set (robopatient.teaching.calibration writes them).
CALIBRATED_KEYS = ("light_max_n", "deep_min_n", "safe_limit_n", "dwell_s", "force_scale")


def with_calibration(config: Config, base_dir: str | Path = ".") -> Config:
    """`config` with the bands of its `teaching.calibration` file (relative to base_dir), if any;
    checked whole again (the bands' order is a rule of the teaching section)."""
    name = config.teaching.calibration
    if not name:
        return config
    path = Path(base_dir) / name
    where = f"teaching.calibration: {path}"
    from robopatient import files
    from robopatient.errors import InputError
    try:  # as a config file: regular, bounded, UTF-8
        values = files.loads_toml(files.read_text(path, "config"), path)
    except InputError as exc:
        raise ConfigError(f"teaching.calibration: cannot read {path}: {exc.detail()}") from exc
    table = values.get("teaching")
    if set(values) != {"teaching"} or not isinstance(table, dict):
        raise ConfigError(f"{where}: expected one [teaching] table")
    for key in table:
        if key not in CALIBRATED_KEYS:
            raise ConfigError(f"{where}: teaching.{key}: not a calibrated setting; allowed: "
                              f"{', '.join(CALIBRATED_KEYS)}")
    try:
        teaching = dataclasses.replace(_build(type(config.teaching), table, "teaching", config.teaching),
                                       calibration=str(path))
        calibrated = dataclasses.replace(config, teaching=teaching)
        check_config(calibrated)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    return calibrated


def config_to_dict(config: Any) -> dict[str, Any]:
    """Plain data (for session.json and for writing TOML back)."""
    return dataclasses.asdict(config)
