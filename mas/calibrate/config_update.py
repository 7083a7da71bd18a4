"""Writing calibration results into the MAS config: atomic, with a backup and a change list."""

from __future__ import annotations

import datetime as dt
import os
import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.config import ConfigError, from_mapping, load_config, to_mapping
from common.files import atomic_write_text
from mas.calibrate.toml_writer import TomlWriteError, dumps_table, replace_section, set_keys
from mas.config import MasConfig
from mas.perception.sensor_head import SensorHeadConfig

SECTION = "sensor_head"
MARKER_PREFIX = "# [sensor_head] written by `mas calibrate"


@dataclass(frozen=True)
class ConfigUpdate:
    path: Path
    old_text: str | None  # None: the file does not exist yet
    new_text: str
    changes: list[tuple[str, Any, Any]]  # dotted key, old value, new value


def current_config(path: Path) -> MasConfig:
    """The config at ``path``, or the defaults when the file does not exist yet."""
    return load_config(MasConfig, path) if path.exists() else MasConfig()


def plan_update(path: Path, new: SensorHeadConfig, command: str) -> ConfigUpdate:
    """The new file text with ``[sensor_head]`` replaced, validated, and what changed."""
    old_text = path.read_text(encoding="utf-8") if path.exists() else None
    old = current_config(path).sensor_head
    stamp = dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    marker = f"{MARKER_PREFIX} {command}` on {stamp}"
    block = dumps_table(SECTION, to_mapping(new))
    try:
        new_text = replace_section(old_text or "", SECTION, block, marker, MARKER_PREFIX)
        from_mapping(MasConfig, tomllib.loads(new_text), source=str(path))
    except (TomlWriteError, ConfigError) as e:
        raise ConfigError(
            str(path), SECTION, f"cannot write the calibration ({e})", "edit the file by hand"
        ) from None
    changes = _diff(_flatten(to_mapping(old)), _flatten(to_mapping(new)))
    return ConfigUpdate(path, old_text, new_text, changes)


def write_update(update: ConfigUpdate) -> Path | None:
    """Write atomically, keeping the previous file as ``F.bak``; returns the backup path."""
    path = update.path
    backup: Path | None = None
    mode = 0o644
    if update.old_text is not None:
        mode = os.stat(path).st_mode & 0o777
        backup = path.with_name(path.name + ".bak")
        shutil.copy2(path, backup)
    atomic_write_text(path, update.new_text, mode)
    return backup


def format_changes(changes: list[tuple[str, Any, Any]], prefix: str = SECTION + ".") -> list[str]:
    if not changes:
        return ["  no change"]
    return [f"  {prefix}{k}: {_show(a)} -> {_show(b)}" for k, a, b in changes]


def plan_key_update(path: Path, table: str, values: dict[str, Any], command: str) -> ConfigUpdate:
    """The new file text with scalar keys of ``[table]`` (dotted) set, validated, and what
    changed (keys relative to ``table``). Every other line and comment is kept."""
    old_text = path.read_text(encoding="utf-8") if path.exists() else None
    old = to_mapping(current_config(path))
    stamp = dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    prefix = f"# [{table}] written by `mas calibrate"
    marker = f"{prefix} {command}` on {stamp}"
    try:
        new_text = set_keys(old_text or "", table, values, marker, prefix)
        new_cfg = from_mapping(MasConfig, tomllib.loads(new_text), source=str(path))
    except (TomlWriteError, ConfigError) as e:
        raise ConfigError(
            str(path), table, f"cannot write the calibration ({e})", "edit the file by hand"
        ) from None
    before, after = _section(old, table), _section(to_mapping(new_cfg), table)
    changes = _diff(_flatten(before), _flatten(after))
    return ConfigUpdate(path, old_text, new_text, changes)


def _section(mapping: Any, table: str) -> Any:
    for part in table.split("."):
        mapping = mapping[part]
    return mapping


def _show(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_show(x) for x in v) + "]"
    return repr(v)


def _flatten(m: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in m.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _diff(old: dict[str, Any], new: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    return [(k, old.get(k), new[k]) for k in new if old.get(k) != new[k]]
