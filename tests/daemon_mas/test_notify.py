"""systemd notification as the MAS uses it: pings only while healthy, STATUS on change or
every interval, and a notify socket that stops reading never blocks the daemon."""

from __future__ import annotations

import socket
from pathlib import Path

from common.sdnotify import SystemdNotifier
from mas.daemon.notify import ServiceNotifier


def receiver(tmp_path: Path) -> tuple[socket.socket, str]:
    path = tmp_path / "notify.sock"
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind(str(path))
    s.setblocking(False)
    return s, str(path)


def drain(s: socket.socket) -> list[str]:
    out = []
    while True:
        try:
            out.append(s.recv(4096).decode())
        except BlockingIOError:
            return out


def test_watchdog_pings_only_while_healthy(tmp_path: Path) -> None:
    """WATCHDOG=1 every interval while healthy; none while unhealthy (systemd then kills it)."""
    s, path = receiver(tmp_path)
    n = ServiceNotifier(
        SystemdNotifier({"NOTIFY_SOCKET": path}), watchdog_s=0.5, status_interval_s=1.0
    )
    n.ready("listening on 127.0.0.1:1")
    for i in range(8):  # 0.0 .. 3.5 s; unhealthy from 2.0 s on
        n.tick(i * 0.5, healthy=i < 4, key="k", text=f"link established | T_a {i} ms")
    got = drain(s)
    assert got[0] == "READY=1\nSTATUS=listening on 127.0.0.1:1"
    assert got.count("WATCHDOG=1") == 4 and n.withheld == 4
    statuses = [m for m in got if m.startswith("STATUS=")]
    assert len(statuses) == 4  # same key: once per status_interval_s (1 s)
    n.tick(4.0, healthy=False, key="other", text="link lost")
    assert drain(s) == ["STATUS=link lost"]  # a state change goes out at once
    n.stopping("stopping")
    assert drain(s) == ["STOPPING=1\nSTATUS=stopping"]
    s.close()


def test_a_full_notify_queue_never_blocks(tmp_path: Path) -> None:
    """When the receiver stops reading, sends fail (counted) instead of blocking the loop."""
    s, path = receiver(tmp_path)
    notifier = SystemdNotifier({"NOTIFY_SOCKET": path})
    for _ in range(2000):
        notifier.watchdog()
    assert notifier.sent > 0 and notifier.failed > 0
    s.close()
