"""HOST:PORT parsing with messages a user can act on."""

from __future__ import annotations


def parse_hostport(text: str, *, what: str = "address") -> tuple[str, int]:
    """Parse ``HOST:PORT`` (IPv6 as ``[::1]:PORT``). Raises ValueError with a fix."""
    host, sep, port_s = text.rpartition(":")
    if not sep or not host:
        raise ValueError(f"{what} {text!r} is not HOST:PORT; write it like 127.0.0.1:47800")
    host = host.strip("[]")
    try:
        port = int(port_s)
    except ValueError:
        raise ValueError(
            f"{what} {text!r} has a bad port {port_s!r}; use a number 0-65535"
        ) from None
    if not 0 <= port <= 65535:
        raise ValueError(f"{what} {text!r}: port {port} is out of range; use 0-65535")
    if not host.replace(".", "").replace("-", "").replace(":", "").isalnum():
        raise ValueError(f"{what} {text!r} has a bad host {host!r}; use an IP address or hostname")
    return host, port
