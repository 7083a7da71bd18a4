"""structlog set-up, called once from each daemon's entry point.

Console rendering on a TTY, JSON lines otherwise (journald captures stdout/stderr under systemd).
A redaction processor keeps secrets out of every log line whatever the caller passes.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import MutableMapping
from typing import Any, Literal, TextIO

import structlog

LogFormat = Literal["auto", "console", "json"]

# Keys whose values never reach a log, whatever the caller binds.
SECRET_KEYS = frozenset({"key", "psk", "secret", "session_key", "password", "token", "key_bytes"})
REDACTED = "<redacted>"


def redact_secrets(
    _logger: Any, _method: str, event: MutableMapping[str, Any]
) -> MutableMapping[str, Any]:
    """structlog processor: replace the value of any secret-looking key, and any raw bytes."""
    for k in list(event):
        lk = k.lower()
        if lk in SECRET_KEYS or lk.endswith(("_key", "_secret", "_psk")):
            event[k] = REDACTED
        elif isinstance(event[k], (bytes, bytearray, memoryview)) and lk not in ("datagram_head",):
            event[k] = f"<{len(event[k])} bytes>"
    return event


def resolve_format(fmt: LogFormat, stream: TextIO) -> Literal["console", "json"]:
    if fmt != "auto":
        return fmt
    if os.environ.get("JOURNAL_STREAM") or os.environ.get("INVOCATION_ID"):
        return "json"
    return "console" if stream.isatty() else "json"


def configure(fmt: LogFormat = "auto", level: str = "info", stream: TextIO | None = None) -> None:
    """Configure structlog for this process. Logs go to stderr so stdout stays for results."""
    out = stream if stream is not None else sys.stderr
    chosen = resolve_format(fmt, out)
    renderer: Any = (
        structlog.dev.ConsoleRenderer(colors=out.isatty())
        if chosen == "console"
        else structlog.processors.JSONRenderer(sort_keys=False)
    )
    structlog.configure(
        processors=[
            structlog.contextvars.merge_contextvars,
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True),
            redact_secrets,
            structlog.processors.StackInfoRenderer(),
            structlog.processors.format_exc_info,
            renderer,
        ],
        wrapper_class=structlog.make_filtering_bound_logger(
            logging.getLevelNamesMapping()[level.upper()]
        ),
        logger_factory=structlog.PrintLoggerFactory(file=out),
        cache_logger_on_first_use=False,
    )
