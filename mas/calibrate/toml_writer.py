"""A small TOML emitter for config values, and an in-place replacement of one config section.

The standard library reads TOML but does not write it. Configs hold only tables, strings,
booleans, integers, finite floats and (nested) arrays of those, so the emitter covers exactly
that. :func:`replace_section` swaps one top-level table (with its sub-tables) in the text of
a file and leaves every other line, comments included, as it was.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from typing import Any

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_HEADER = re.compile(r"^\s*\[(?!\[)\s*(?P<name>[^\]#]+?)\s*\]\s*(#.*)?$")
_ARRAY_HEADER = re.compile(r"^\s*\[\[\s*(?P<name>[^\]#]+?)\s*\]\]\s*(#.*)?$")


class TomlWriteError(ValueError):
    """A value TOML cannot hold, or a file layout this writer will not edit safely."""


def _basic_string(text: str) -> str:
    # JSON's escapes are TOML's, but JSON leaves DEL (U+007F) bare and TOML forbids it
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def format_key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _basic_string(key)


def format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise TomlWriteError(f"cannot write the non-finite number {value!r} to a config")
        text = repr(value)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(value, str):
        return _basic_string(value)
    if isinstance(value, Sequence):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    raise TomlWriteError(f"cannot write a {type(value).__name__} to a config")


def dumps_table(name: str, table: Mapping[str, Any]) -> str:
    """``[name]`` with its scalar keys, then each sub-mapping as ``[name.sub]`` (recursively)."""
    lines: list[str] = []
    scalars = [(k, v) for k, v in table.items() if not isinstance(v, Mapping)]
    subtables = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
    if scalars or not subtables:
        lines.append(f"[{name}]")
        lines += [f"{format_key(k)} = {format_value(v)}" for k, v in scalars]
    for k, sub in subtables:
        if lines:
            lines.append("")
        lines.append(dumps_table(f"{name}.{format_key(k)}", sub).rstrip("\n"))
    return "\n".join(lines) + "\n"


def _table_path(name: str) -> list[str]:
    return [part.strip().strip('"').strip("'") for part in name.split(".")]


def replace_section(
    text: str, section: str, new_block: str, marker: str = "", marker_prefix: str = ""
) -> str:
    """``text`` with the tables ``[section]`` and ``[section.*]`` replaced by ``new_block``.

    The block goes where the section's first table was, or at the end. Comment lines just
    above the next foreign table stay with it; ``marker`` is written above the block and
    earlier signature lines starting with ``marker_prefix`` are dropped, so they do not pile up. Everything else is kept
    byte for byte. Raises TomlWriteError when the section is written in a form this function
    cannot replace by lines (dotted keys or an inline table at the top level).
    """
    lines = text.splitlines(keepends=True)
    keep: list[str] = []
    insert_at: int | None = None
    inside = False
    pending: list[str] = []  # lines after a removed table that may belong to the next one
    for line in lines:
        array = _ARRAY_HEADER.match(line)
        header = _HEADER.match(line)
        if array and _table_path(array.group("name"))[0] == section:
            raise TomlWriteError(f"[[{section}...]] arrays of tables cannot be replaced")
        if header:
            path = _table_path(header.group("name"))
            if path[0] == section:
                if insert_at is None:
                    prefix = (marker_prefix or marker).strip()
                    while keep and prefix and keep[-1].strip().startswith(prefix):
                        keep.pop()
                    insert_at = len(keep)
                inside = True
                pending = []
                continue
            if inside:
                keep.extend(_trailing_comments(pending))
                pending = []
            inside = False
        if inside:
            pending.append(line)
        else:
            keep.append(line)
    if inside:
        keep.extend(_trailing_comments(pending))
    if insert_at is None and _defines(text, section):
        raise TomlWriteError(
            f"the file defines {section} with dotted keys or an inline table; move it into "
            f"[{section}] tables or delete it, then run again"
        )
    block = (marker + "\n" if marker else "") + new_block
    if insert_at is None:
        body = "".join(keep)
        if body and not body.endswith("\n"):
            body += "\n"
        sep = "\n" if body.strip() else ""
        result = body + sep + block
    else:
        before, after = "".join(keep[:insert_at]), "".join(keep[insert_at:])
        if after and not after.startswith("\n"):
            block += "\n"
        result = before + block + after
    _check_only_section_changed(text, result, section)
    return result


def _defines(text: str, section: str) -> bool:
    try:
        return section in tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise TomlWriteError(f"the config does not parse ({e})") from None


def _trailing_comments(pending: list[str]) -> list[str]:
    """The comment/blank lines at the end of a removed table: they introduce the next one."""
    tail: list[str] = []
    for line in reversed(pending):
        if line.strip() == "" or line.lstrip().startswith("#"):
            tail.append(line)
        else:
            break
    tail.reverse()
    # keep comments only; a single separating blank line is re-added by the caller's layout
    while tail and tail[0].strip() == "":
        tail.pop(0)
    return (["\n"] if tail else []) + tail


def _check_only_section_changed(old: str, new: str, section: str) -> None:
    try:
        before = tomllib.loads(old) if old.strip() else {}
        after = tomllib.loads(new)
    except tomllib.TOMLDecodeError as e:
        raise TomlWriteError(f"the edited config would not parse ({e})") from None
    before.pop(section, None)
    if section not in after:
        raise TomlWriteError(f"the [{section}] section did not make it into the file")
    after.pop(section)
    if before != after:
        raise TomlWriteError(
            f"replacing [{section}] would change other settings; the file defines "
            f"{section} with dotted keys or an inline table: move it into [{section}] tables"
        )


def _comment_start(rest: str) -> int:
    """Index of the ``#`` starting a comment in ``rest`` (the text after ``key =``), or -1."""
    quote: str | None = None
    escaped = False
    for i, ch in enumerate(rest):
        if quote == '"':
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                quote = None
        elif quote == "'":
            if ch == "'":
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return i
    return -1


def set_keys(
    text: str,
    table: str,
    values: Mapping[str, Any],
    marker: str = "",
    marker_prefix: str = "",
) -> str:
    """``text`` with the scalar keys of table ``[table]`` (dotted, e.g. ``inclinometer.mount``)
    set to ``values``, changing nothing else: every other line, and each edited line's trailing
    comment, stay as they were. Missing keys are added after the table's last key; a missing
    table is appended at the end. ``marker`` is written above the table header (earlier lines
    starting with ``marker_prefix`` are dropped there). Raises TomlWriteError when the table is
    written in a form this function cannot edit by lines (dotted keys, inline tables,
    multi-line values), so the result would differ from the request.
    """
    path = _table_path(table)
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    start = end = None
    for i, line in enumerate(lines):
        header = _HEADER.match(line) or _ARRAY_HEADER.match(line)
        if header is None:
            continue
        if start is not None:
            end = i
            break
        if _HEADER.match(line) and _table_path(header.group("name")) == path:
            start = i
    pending = dict(values)
    if start is None:
        block = [f"[{table}]\n"] + [
            f"{format_key(k)} = {format_value(v)}\n" for k, v in pending.items()
        ]
        body = "".join(lines)
        sep = "\n" if body.strip() else ""
        result = body + sep + (marker + "\n" if marker else "") + "".join(block)
    else:
        end = len(lines) if end is None else end
        last_key = start
        for i in range(start + 1, end):
            m = re.match(r"^(\s*)([A-Za-z0-9_-]+)(\s*=\s*)(.*?)(\r?\n)$", lines[i])
            if m is None:
                continue
            last_key = i
            key = m.group(2)
            if key not in pending:
                continue
            rest = m.group(4)
            hash_at = _comment_start(rest)
            comment = ""
            if hash_at >= 0:
                value_part = rest[:hash_at]
                gap = value_part[len(value_part.rstrip()) :]
                comment = (gap or "  ") + rest[hash_at:]
            new_value = format_value(pending.pop(key))
            lines[i] = f"{m.group(1)}{key}{m.group(3)}{new_value}{comment}{m.group(5)}"
        added = [f"{format_key(k)} = {format_value(v)}\n" for k, v in pending.items()]
        lines[last_key + 1 : last_key + 1] = added
        if marker:
            prefix = (marker_prefix or marker).strip()
            at = start
            while at > 0 and prefix and lines[at - 1].strip().startswith(prefix):
                del lines[at - 1]
                at -= 1
            lines.insert(at, marker + "\n")
        result = "".join(lines)
    _check_keys_set(text, result, path, values)
    return result


def _check_keys_set(old: str, new: str, path: list[str], values: Mapping[str, Any]) -> None:
    try:
        before = tomllib.loads(old) if old.strip() else {}
        after = tomllib.loads(new)
    except tomllib.TOMLDecodeError as e:
        raise TomlWriteError(f"the edited config would not parse ({e})") from None
    node: Any = before
    for part in path:
        if not isinstance(node, dict):
            raise TomlWriteError(f"[{'.'.join(path)}] is not a table in this file")
        node = node.setdefault(part, {})
    if not isinstance(node, dict):
        raise TomlWriteError(f"[{'.'.join(path)}] is not a table in this file")
    node.update(values)
    if before != after:
        raise TomlWriteError(
            f"setting keys of [{'.'.join(path)}] by lines would change other settings; the "
            "file writes that table with dotted keys, an inline table or multi-line values: "
            f"move it into a plain [{'.'.join(path)}] table"
        )
