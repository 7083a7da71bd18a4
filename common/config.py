"""Typed configuration from TOML.

Config sections are frozen dataclasses. Field metadata (plain dict keys, so pure packages need not
import this module) describes the checks:

    ge, gt, le, lt   numeric limits
    choices          allowed values
    help             one line shown in errors

A bad value raises :class:`ConfigError`, which names the file, the dotted key, what was expected
and how to fix it. Unknown keys are errors too (with a spelling suggestion), because a typo that
silently falls back to a default is how robots get driven with the wrong CG height.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin

T = TypeVar("T")


class ConfigError(Exception):
    """A configuration problem a user can fix. ``str()`` is the whole one-line message."""

    def __init__(self, source: str, key: str, problem: str, fix: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        self.fix = fix
        where = f"{source}: key '{key}'" if key else source
        super().__init__(f"{where}: {problem}. Fix: {fix}")


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning every failure into a ConfigError naming the file."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(
            str(p), "", "file not found", "check the path, or copy an example from deploy/"
        ) from None
    except IsADirectoryError:
        raise ConfigError(
            str(p), "", "is a directory, not a TOML file", "pass the path of a .toml file"
        ) from None
    except PermissionError:
        raise ConfigError(
            str(p), "", "permission denied", f"make it readable: chmod u+r {p}"
        ) from None
    try:
        return tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(str(p), "", "is not UTF-8 text", "save the file as UTF-8 TOML") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(
            str(p), "", f"is not valid TOML ({e})", "correct the syntax at that line"
        ) from None


def load_config(cls: type[T], path: str | Path) -> T:
    """Load and validate a whole config file into ``cls``."""
    return from_mapping(cls, load_toml(path), source=str(path))


def from_mapping(
    cls: type[T], data: Mapping[str, Any], *, source: str = "<config>", prefix: str = ""
) -> T:
    """Build dataclass ``cls`` from a mapping, validating every key against its field spec."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    if not isinstance(data, Mapping):
        raise ConfigError(
            source,
            prefix or "<root>",
            f"expected a table, got {_describe(data)}",
            f"write [{prefix}] as a TOML table" if prefix else "use TOML tables at the top level",
        )
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = (
                f"did you mean '{_join(prefix, close[0])}'?"
                if close
                else f"remove it; known keys here: {', '.join(sorted(fields))}"
            )
            raise ConfigError(source, _join(prefix, str(key)), "unknown key", hint)
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        if name not in data:
            continue
        kwargs[name] = _convert(hints[name], data[name], f.metadata, source, _join(prefix, name))
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError) as e:
        # Cross-field checks in __post_init__ raise ValueError("key: problem; fix").
        key, _, rest = str(e).partition(": ")
        problem, _, fix = rest.partition("; ")
        if not rest:
            key, problem, fix = "", str(e), "correct the values"
        raise ConfigError(
            source, _join(prefix, key) if key else prefix, problem, fix or "correct the value"
        ) from None


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, str):
        return f"string {value!r}"
    return f"{type(value).__name__} {value!r}"


def _convert(tp: Any, value: Any, meta: Mapping[str, Any], source: str, key: str) -> Any:
    help_ = f" ({meta['help']})" if meta.get("help") else ""
    origin = get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        members = [a for a in get_args(tp) if a is not type(None)]
        if len(members) == 1:
            return _convert(members[0], value, meta, source, key)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return from_mapping(tp, value, source=source, prefix=key)
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise ConfigError(
                source,
                key,
                f"expected one of {', '.join(map(repr, choices))}, got {_describe(value)}{help_}",
                f"set {key} = {choices[0]!r} or another allowed value",
            )
        return value
    if origin in (tuple, list):
        if not isinstance(value, list):
            raise ConfigError(
                source,
                key,
                f"expected an array, got {_describe(value)}{help_}",
                f"write {key} = [ ... ]",
            )
        args = get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(
                    source,
                    key,
                    f"expected an array of {len(args)} values, got {len(value)}{help_}",
                    f"give exactly {len(args)} values",
                )
            return tuple(
                _convert(a, v, {}, source, f"{key}[{i}]")
                for i, (a, v) in enumerate(zip(args, value, strict=True))
            )
        elem = args[0] if args else Any
        items = [_convert(elem, v, {}, source, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else list(items)
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(
                source,
                key,
                f"expected true or false, got {_describe(value)}{help_}",
                f"set {key} = true or false",
            )
        return value
    if tp in (float, int):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(
                source,
                key,
                f"expected a number, got {_describe(value)}{help_}",
                f"set {key} to a number",
            )
        if tp is int and not isinstance(value, int):
            raise ConfigError(
                source,
                key,
                f"expected a whole number, got {value!r}{help_}",
                f"set {key} to an integer",
            )
        if not math.isfinite(value):
            raise ConfigError(
                source,
                key,
                f"expected a finite number, got {value!r}{help_}",
                f"set {key} to a finite number",
            )
        _check_limits(value, meta, source, key, help_)
        return tp(value)
    if tp is str or tp is Path:
        if not isinstance(value, str):
            raise ConfigError(
                source,
                key,
                f"expected a string, got {_describe(value)}{help_}",
                f'set {key} = "..."',
            )
        allowed: tuple[Any, ...] = tuple(meta.get("choices", ()))
        if allowed and value not in allowed:
            raise ConfigError(
                source,
                key,
                f"expected one of {', '.join(map(repr, allowed))}, got {value!r}{help_}",
                f"set {key} to one of those",
            )
        return Path(value) if tp is Path else value
    raise TypeError(f"config field {key}: unsupported type {tp!r}")


def _check_limits(value: float, meta: Mapping[str, Any], source: str, key: str, help_: str) -> None:
    symbols = {"ge": ">=", "gt": ">", "le": "<=", "lt": "<"}
    failed = (
        ("ge" in meta and not value >= meta["ge"])
        or ("gt" in meta and not value > meta["gt"])
        or ("le" in meta and not value <= meta["le"])
        or ("lt" in meta and not value < meta["lt"])
    )
    if failed:
        bounds = [f"{sym} {meta[n]}" for n, sym in symbols.items() if n in meta]
        raise ConfigError(
            source,
            key,
            f"expected a value {' and '.join(bounds)}, got {value}{help_}",
            f"set {key} within that range",
        )


def to_mapping(obj: Any) -> Any:
    """The inverse of from_mapping, for writing configs back (calibration) and for reports."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {
            f.name: to_mapping(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if getattr(obj, f.name) is not None
        }
    if isinstance(obj, (list, tuple)):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj
