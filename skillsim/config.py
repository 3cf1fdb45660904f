"""Typed, frozen configuration and its TOML loader.

Every configurable part of the simulation is a frozen dataclass with defaults. TOML tables
override fields; unknown keys and wrong types raise :class:`ConfigError` naming the file and
the key. SI units everywhere (m, s, N, kg); field names carry the unit where it helps.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar


class SkillsimError(Exception):
    """An error caused by user input: the CLI prints its message on one line and exits 2."""


class ConfigError(SkillsimError, ValueError):
    """A malformed or invalid configuration value; the message names the source and key."""


T = TypeVar("T")


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        return "an array of numbers"
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _coerce(tp: Any, value: Any, where: str) -> Any:
    """Check ``value`` against the annotation ``tp``; return it in canonical form."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(typing.get_args(tp)):  # optional: unset
            return None
        return _coerce(args[0], value, where)
    bad = ConfigError(f"{where}: expected {_describe(tp)}, got {value!r}")
    if origin is typing.Literal:
        if value not in typing.get_args(tp):
            raise bad
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise bad
        return _coerce_tuple(tp, value, where)
    if tp in (float, int, bool, str):
        return _coerce_scalar(tp, value, where, bad)
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):  # built already
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return build(tp, value, where)
    raise TypeError(f"unsupported config annotation {tp!r} at {where}")


def _coerce_tuple(tp: Any, value: list | tuple, where: str) -> tuple:
    """``value``'s items checked against the tuple annotation ``tp``, and their count."""
    item_tp = typing.get_args(tp)[0]
    items = tuple(_coerce(item_tp, v, f"{where}[{i}]") for i, v in enumerate(value))
    args = typing.get_args(tp)
    if args[-1] is not Ellipsis and len(items) != len(args):
        raise ConfigError(f"{where}: expected {len(args)} numbers, got {len(items)}")
    return items


def _coerce_scalar(tp: type, value: Any, where: str, bad: ConfigError) -> Any:
    """``value`` checked against ``tp`` (float, int, bool or str; a float is finite, and a
    bool is not a number); raises ``bad`` where it is not one."""
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise bad
    if not isinstance(value, tp):
        raise bad
    return value


def field_types(cls: type) -> dict[str, Any]:
    """Resolved type annotations of a config dataclass's fields."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def check_keys(cls: type, data: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Validate and coerce the keys of ``data`` against ``cls``'s fields (no construction)."""
    table = where.removesuffix(": ")
    if not isinstance(data, Mapping):
        raise ConfigError(f"{table}: expected a table of keys, got {data!r}")
    types_ = field_types(cls)
    unknown = sorted(set(data) - set(types_))
    if unknown:
        raise ConfigError(
            f"{table}: unknown key {unknown[0]!r} (expected one of: {', '.join(sorted(types_))})"
        )
    return {k: _coerce(types_[k], v, _within(where, k)) for k, v in data.items()}


def _within(where: str, key: object) -> str:
    """The name of ``key`` in the table ``where`` (a file's top level ends in ": ")."""
    return f"{where}{key}" if where.endswith(": ") else f"{where}.{key}"


def build(cls: type[T], data: Mapping[str, Any], where: str) -> T:
    """Construct config dataclass ``cls`` from a TOML table; errors name ``where`` and the key
    (``where`` ending in ": " is a file's top level, e.g. ``"study.toml: "``)."""
    values = check_keys(cls, data, where)
    try:
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(_within(where, exc)) from None


def replace(obj: T, where: str, **changes: Any) -> T:
    """``dataclasses.replace`` with the same key and type checks as :func:`build`."""
    values = check_keys(type(obj), changes, where)
    try:
        return dataclasses.replace(obj, **values)
    except ConfigError as exc:
        raise ConfigError(_within(where, exc)) from None


def bounded(
    default: Any,
    low: float,
    high: float,
    unit: str = "",
    *,
    above: bool = False,
    below: bool = False,
) -> Any:
    """A config field whose value (each element, for a tuple) lies in [``low``, ``high``]
    (``low`` excluded if ``above``, ``high`` if ``below``), in ``unit``; checked by
    :func:`check_bounds`."""
    metadata = {"bounds": (low, high, above), "below": below, "unit": unit}
    return dataclasses.field(default=default, metadata=metadata)


def _span(low: float, high: float, above: bool, below: bool, unit: str) -> str:
    """The words for a range, e.g. "more than 0 and less than 0.001 m"."""
    if math.isinf(high):
        return f"{'more than' if above else 'at least'} {low:g}{unit}"
    if not above and not below:
        return f"{low:g} to {high:g}{unit}"
    lower = f"{'more than' if above else 'at least'} {low:g}"
    return f"{lower} and {'less than' if below else 'at most'} {high:g}{unit}"


def check_bounds(obj: Any) -> None:
    """Check every :func:`bounded` field of the config dataclass ``obj`` that is set (not
    None); the error names the field, its range and unit."""
    for f in dataclasses.fields(obj):
        if "bounds" not in f.metadata:
            continue
        low, high, above = f.metadata["bounds"]
        below = f.metadata["below"]
        value = getattr(obj, f.name)
        if value is None:  # an optional field left unset
            continue
        values = value if isinstance(value, tuple) else (value,)
        inside = all(
            (low < v if above else low <= v) and (v < high if below else v <= high) for v in values
        )
        unit = f" {f.metadata['unit']}" if f.metadata["unit"] else ""
        each = "each " if isinstance(value, tuple) else ""
        require(inside, f.name, each + _span(low, high, above, below, unit), value)


def require(condition: bool, key: str, expectation: str, value: Any) -> None:
    """Raise ``ConfigError("key: expected ..., got ...")`` unless ``condition``."""
    if not condition:
        raise ConfigError(f"{key}: expected {expectation}, got {value!r}")


def load_toml(path: Path) -> dict[str, Any]:
    """Read a TOML file; a missing or malformed file raises :class:`ConfigError`."""
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None


def to_dict(obj: Any) -> Any:
    """A JSON-ready view of a (nested) config dataclass."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_dict(v) for v in obj]
    return obj
