"""systemd service notification (``Type=notify``) in pure Python, without libsystemd.

    notifier = SystemdNotifier()          # reads $NOTIFY_SOCKET; a no-op when it is absent
    notifier.ready("listening on 0.0.0.0:47800")
    interval = watchdog_interval()        # seconds between pings, or None (no WatchdogSec)
    ...                                   # in the control loop, only while it is healthy:
    notifier.watchdog()
    notifier.status("driving, link ok")
    notifier.stopping()

The protocol (sd_notify(3)): one datagram of newline-separated ``KEY=VALUE`` lines to the
AF_UNIX socket named by ``$NOTIFY_SOCKET``; a leading ``@`` means an abstract socket (a NUL
byte in the address). ``WATCHDOG=1`` must arrive at least every ``$WATCHDOG_USEC``
microseconds, so we ping at half that; ``$WATCHDOG_PID``, when set, names the process the
watchdog is for. Sending never raises: a lost notification must not take the daemon down.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Mapping

import structlog

log = structlog.get_logger(__name__)

MAX_STATUS = 200  # keep STATUS= one readable line in `systemctl status`


def socket_address(env: Mapping[str, str] | None = None) -> str | None:
    """The notify socket address from ``$NOTIFY_SOCKET`` (``@name`` -> ``\\0name``), or None."""
    value = (os.environ if env is None else env).get("NOTIFY_SOCKET", "")
    if not value:
        return None
    if value.startswith("@"):
        return "\0" + value[1:]
    if value.startswith("/"):
        return value
    return None  # vsock and other families are not used by systemd for services


def watchdog_interval(env: Mapping[str, str] | None = None, pid: int | None = None) -> float | None:
    """Seconds between ``WATCHDOG=1`` pings (half of ``$WATCHDOG_USEC``), or None if not asked.

    None too when ``$WATCHDOG_PID`` names another process (the watchdog is not ours)."""
    e = os.environ if env is None else env
    try:
        usec = int(e.get("WATCHDOG_USEC", ""))
    except ValueError:
        return None
    if usec <= 0:
        return None
    wpid = e.get("WATCHDOG_PID")
    if wpid:
        try:
            if int(wpid) != (os.getpid() if pid is None else pid):
                return None
        except ValueError:
            return None
    return usec / 2 / 1e6


def one_line(text: str) -> str:
    """Collapse a status text to one line of at most MAX_STATUS characters."""
    flat = " ".join(text.split())
    return flat if len(flat) <= MAX_STATUS else flat[: MAX_STATUS - 1] + "…"


class SystemdNotifier:
    """Sends notifications to systemd; every method is a cheap no-op outside systemd."""

    def __init__(self, env: Mapping[str, str] | None = None) -> None:
        self.address = socket_address(env)
        self._sock: socket.socket | None = None
        self._warned = False
        self.sent = 0
        self.failed = 0

    @property
    def enabled(self) -> bool:
        return self.address is not None

    def notify(self, **fields: str | int) -> bool:
        """Send ``KEY=VALUE`` lines in one datagram; True when it was sent."""
        if self.address is None or not fields:
            return False
        lines = []
        for key, value in fields.items():
            text = one_line(value) if key == "STATUS" and isinstance(value, str) else str(value)
            if "\n" in text:
                raise ValueError(f"{key}: notification values must be one line")
            lines.append(f"{key}={text}")
        data = "\n".join(lines).encode("utf-8")
        try:
            if self._sock is None:
                # non-blocking: a full notify queue (systemd busy) must never stall the caller
                flags = socket.SOCK_DGRAM | socket.SOCK_CLOEXEC | socket.SOCK_NONBLOCK
                self._sock = socket.socket(socket.AF_UNIX, flags)
            self._sock.sendto(data, self.address)
        except OSError as e:
            self.failed += 1
            if not self._warned:  # once: systemd may be restarting; do not flood the journal
                log.warning("sd_notify_failed", socket=self.address.lstrip("\0"), error=str(e))
                self._warned = True
            return False
        self.sent += 1
        return True

    def ready(self, status: str | None = None) -> bool:
        """Start-up finished: systemd considers the unit started."""
        if status is None:
            return self.notify(READY=1)
        return self.notify(READY=1, STATUS=status)

    def watchdog(self) -> bool:
        """Keep-alive. Call only while the control loop is healthy."""
        return self.notify(WATCHDOG=1)

    def status(self, text: str) -> bool:
        """The one-line state shown by ``systemctl status``."""
        return self.notify(STATUS=text)

    def stopping(self, status: str | None = None) -> bool:
        if status is None:
            return self.notify(STOPPING=1)
        return self.notify(STOPPING=1, STATUS=status)

    def watchdog_trigger(self) -> bool:
        """Tell systemd the service is unhealthy now (``WATCHDOG=trigger``, systemd >= 243)."""
        return self.notify(WATCHDOG="trigger")

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


_default: SystemdNotifier | None = None


def notify(**fields: str | int) -> bool:
    """Module-level convenience: ``notify(READY=1, STATUS="ok")`` using ``$NOTIFY_SOCKET``."""
    global _default  # noqa: PLW0603 - one process-wide notifier, created on first use
    if _default is None:
        _default = SystemdNotifier()
    return _default.notify(**fields)
