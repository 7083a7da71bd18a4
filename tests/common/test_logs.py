"""Logging set-up: the chosen renderer, and secrets never reaching the output."""

import io
import json

import structlog

from common.logs import configure


def test_json_lines_and_redaction():
    """JSON format writes one object per line, with secret-looking keys and raw bytes redacted."""
    buf = io.StringIO()
    configure("json", stream=buf)
    structlog.get_logger().info(
        "handshake", key="00" * 32, session_key=b"\x01" * 32, peer="127.0.0.1"
    )
    line = json.loads(buf.getvalue().strip())
    assert line["event"] == "handshake" and line["peer"] == "127.0.0.1"
    assert line["key"] == "<redacted>" and line["session_key"] == "<redacted>"
    assert "00" * 32 not in buf.getvalue()


def test_console_format():
    """Console format renders the event readably, not as JSON."""
    buf = io.StringIO()
    configure("console", stream=buf)
    structlog.get_logger().warning("budget broken", ta_ms=120)
    out = buf.getvalue()
    assert "budget broken" in out and "ta_ms" in out and not out.lstrip().startswith("{")
