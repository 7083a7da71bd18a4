"""systemd notification for the MAS (``Type=notify``), on top of common.sdnotify.

READY=1 once the link socket is bound and the drivers are open; WATCHDOG=1 every
WATCHDOG_USEC/2, only while the daemon reports itself healthy (loop, cycle and motor tasks
alive and on time), so systemd kills a hung process; STATUS= one line when its state part
changes or every ``status_interval_s``; STOPPING=1 on shutdown. All of it is a no-op outside
systemd.
"""

from __future__ import annotations

from common.sdnotify import SystemdNotifier, watchdog_interval


class ServiceNotifier:
    def __init__(
        self,
        notifier: SystemdNotifier | None = None,
        *,
        watchdog_s: float | None = None,
        status_interval_s: float = 1.0,
    ) -> None:
        self.notifier = notifier or SystemdNotifier()
        self.watchdog_s = watchdog_s if watchdog_s is not None else watchdog_interval()
        self.status_interval_s = status_interval_s
        self._last_ping: float | None = None
        self._last_status_t: float | None = None
        self._last_key: str | None = None
        self.pings = 0
        self.withheld = 0  # pings not sent because the daemon was unhealthy

    @property
    def poll_s(self) -> float:
        """How often :meth:`tick` should run."""
        candidates = [self.status_interval_s / 2, 0.25]
        if self.watchdog_s is not None:
            candidates.append(self.watchdog_s / 4)
        return max(0.01, min(candidates))

    def ready(self, status: str) -> None:
        self.notifier.ready(status)

    def tick(self, now: float, *, healthy: bool, key: str, text: str) -> None:
        """Ping the watchdog if due and healthy; send STATUS if ``key`` changed or due."""
        if self.watchdog_s is not None and (
            self._last_ping is None or now - self._last_ping >= self.watchdog_s
        ):
            if healthy:
                self.notifier.watchdog()
                self._last_ping = now
                self.pings += 1
            else:
                self.withheld += 1
        if (
            key != self._last_key
            or self._last_status_t is None
            or now - self._last_status_t >= self.status_interval_s
        ):
            self.notifier.status(text)
            self._last_key = key
            self._last_status_t = now

    def stopping(self, status: str) -> None:
        self.notifier.stopping(status)

    def close(self) -> None:
        self.notifier.close()
