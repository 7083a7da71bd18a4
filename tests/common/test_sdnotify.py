"""systemd notify: datagrams reach a real AF_UNIX socket (path and abstract); no-op outside systemd."""

import os
import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from common.sdnotify import MAX_STATUS, SystemdNotifier, socket_address, watchdog_interval


@pytest.fixture
def path_socket(tmp_path: Path) -> Iterator[tuple[str, socket.socket]]:
    path = str(tmp_path / "notify")
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind(path)
    s.settimeout(2.0)
    yield path, s
    s.close()


@pytest.fixture
def abstract_socket() -> Iterator[tuple[str, socket.socket]]:
    name = f"turnover-guard-test-{os.getpid()}-{id(object())}"
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind("\0" + name)
    s.settimeout(2.0)
    yield "@" + name, s
    s.close()


def test_ready_status_watchdog_stopping_on_path_socket(
    path_socket: tuple[str, socket.socket],
) -> None:
    """READY, STATUS, WATCHDOG and STOPPING arrive as newline-separated KEY=VALUE datagrams."""
    path, server = path_socket
    n = SystemdNotifier({"NOTIFY_SOCKET": path})
    assert n.enabled
    assert n.ready("listening on 0.0.0.0:47800")
    assert server.recv(4096) == b"READY=1\nSTATUS=listening on 0.0.0.0:47800"
    assert n.watchdog()
    assert server.recv(4096) == b"WATCHDOG=1"
    assert n.status("link ok\nrtt 3 ms")  # a status is forced onto one line
    assert server.recv(4096) == b"STATUS=link ok rtt 3 ms"
    assert n.stopping()
    assert server.recv(4096) == b"STOPPING=1"
    assert n.sent == 4
    n.close()


def test_abstract_socket(abstract_socket: tuple[str, socket.socket]) -> None:
    """A leading '@' in NOTIFY_SOCKET addresses an abstract socket."""
    name, server = abstract_socket
    assert socket_address({"NOTIFY_SOCKET": name}) == "\0" + name[1:]
    n = SystemdNotifier({"NOTIFY_SOCKET": name})
    assert n.ready()
    assert server.recv(4096) == b"READY=1"
    n.close()


def test_noop_without_socket() -> None:
    """Without NOTIFY_SOCKET every call is a no-op returning False."""
    n = SystemdNotifier({})
    assert not n.enabled
    assert n.ready() is False and n.watchdog() is False and n.status("x") is False
    assert n.sent == 0 and n.failed == 0


def test_send_failure_never_raises(tmp_path: Path) -> None:
    """A socket that does not exist (systemd gone) is counted, not raised."""
    n = SystemdNotifier({"NOTIFY_SOCKET": str(tmp_path / "missing")})
    assert n.watchdog() is False and n.watchdog() is False
    assert n.failed == 2


def test_long_status_truncated(path_socket: tuple[str, socket.socket]) -> None:
    """STATUS longer than MAX_STATUS characters is cut to one readable line."""
    path, server = path_socket
    n = SystemdNotifier({"NOTIFY_SOCKET": path})
    n.status("x" * 1000)
    data = server.recv(8192).decode()
    assert data.startswith("STATUS=x") and len(data) == len("STATUS=") + MAX_STATUS
    n.close()


@pytest.mark.parametrize(
    ("env", "expected"),
    [
        ({"WATCHDOG_USEC": "2000000"}, 1.0),
        ({"WATCHDOG_USEC": "500000", "WATCHDOG_PID": "4242"}, 0.25),
        ({"WATCHDOG_USEC": "500000", "WATCHDOG_PID": "1"}, None),
        ({"WATCHDOG_USEC": "0"}, None),
        ({"WATCHDOG_USEC": "soon"}, None),
        ({}, None),
    ],
)
def test_watchdog_interval(env: dict[str, str], expected: float | None) -> None:
    """Ping interval is half of WATCHDOG_USEC, only when WATCHDOG_PID is absent or ours."""
    assert watchdog_interval(env, pid=4242) == expected


def test_relative_or_odd_socket_ignored() -> None:
    """Only absolute paths and '@' abstract names are used; anything else disables notify."""
    assert socket_address({"NOTIFY_SOCKET": "relative/sock"}) is None
    assert socket_address({"NOTIFY_SOCKET": "vsock:2:1234"}) is None
