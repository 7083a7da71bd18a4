"""A fault-injecting UDP proxy between the RCS and the MAS (this kernel has no netem).

    python -m protocol.faultproxy --listen 127.0.0.1:47801 --upstream 127.0.0.1:47800 \\
        --drop 0.2 --delay-ms 20 --jitter-ms 5 --duplicate 0.05 --reorder 0.05 --corrupt 0.01 --seed 1

Point the RCS's ``[link] peer`` at ``--listen``. Every impairment takes one value for both
directions or two as ``C2S,S2C`` (client->server, server->client), e.g. ``--drop 0,0.3``. Each
client address gets its own upstream socket, so the MAS sees one address per client. On exit
(Ctrl-C, SIGTERM or ``--duration-s``) it prints the counts per direction as JSON on stdout.
The impairments come from protocol.faults, the same seeded model the virtual-time runner uses.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import signal
import sys
from collections.abc import Sequence
from typing import Any, cast

import structlog

from common.cli import add_log_format
from common.logs import configure
from common.netaddr import parse_hostport
from protocol.events import Address
from protocol.faults import FaultConfig, FaultModel, directional_models

log = structlog.get_logger(__name__)


class _Front(asyncio.DatagramProtocol):
    def __init__(self, proxy: FaultProxy) -> None:
        self.proxy = proxy

    def datagram_received(self, data: bytes, addr: Address) -> None:
        self.proxy._from_client(data, addr)

    def error_received(self, exc: Exception) -> None:
        log.debug("proxy client-side socket error", error=str(exc))


class _Back(asyncio.DatagramProtocol):
    """The upstream socket of one client; buffers until it is open."""

    def __init__(self, proxy: FaultProxy, client: Address) -> None:
        self.proxy = proxy
        self.client = client
        self.transport: asyncio.DatagramTransport | None = None
        self.waiting: list[bytes] = []
        self.closed = False

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)
        for data in self.waiting:
            self.transport.sendto(data)
        self.waiting.clear()

    def datagram_received(self, data: bytes, addr: Address) -> None:
        self.proxy._from_server(data, self.client)

    def error_received(self, exc: Exception) -> None:
        log.debug("proxy upstream socket error", error=str(exc))  # MAS not up yet: normal

    def send(self, data: bytes) -> None:
        if self.closed:
            return
        if self.transport is None:
            self.waiting.append(data)
        else:
            self.transport.sendto(data)

    def close(self) -> None:
        self.closed = True
        if self.transport is not None:
            self.transport.close()


class FaultProxy:
    """UDP proxy applying a FaultModel per direction. ``await start(listen)``, then ``close()``.

    ``counts()`` gives each direction's FaultCounts and how many client addresses were seen.
    """

    def __init__(
        self,
        upstream: tuple[str, int],
        c2s: FaultModel,
        s2c: FaultModel,
        *,
        max_clients: int = 16,
    ) -> None:
        self.upstream = upstream
        self.c2s = c2s
        self.s2c = s2c
        self.max_clients = max_clients
        self._front: asyncio.DatagramTransport | None = None
        self._backs: dict[Address, _Back] = {}
        self._tasks: set[asyncio.Task[Any]] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._clients_seen = 0

    async def start(self, listen: tuple[str, int]) -> Address:
        """Bind the client-facing socket; returns the bound (host, port)."""
        self._loop = asyncio.get_running_loop()
        transport, _ = await self._loop.create_datagram_endpoint(
            lambda: _Front(self), local_addr=listen
        )
        self._front = transport
        return cast(Address, transport.get_extra_info("sockname"))

    def counts(self) -> dict[str, Any]:
        return {
            "c2s": self.c2s.counts().to_dict(),
            "s2c": self.s2c.counts().to_dict(),
            "clients": self._clients_seen,
        }

    def close(self) -> None:
        for back in self._backs.values():
            back.close()
        self._backs.clear()
        for task in self._tasks:
            task.cancel()
        if self._front is not None:
            self._front.close()
            self._front = None

    def _from_client(self, data: bytes, client: Address) -> None:
        loop = self._loop
        assert loop is not None
        back = self._backs.get(client) or self._open_back(client)
        for at, payload in self.c2s.process(data, loop.time()):
            loop.call_at(at, back.send, payload)

    def _from_server(self, data: bytes, client: Address) -> None:
        loop = self._loop
        assert loop is not None
        for at, payload in self.s2c.process(data, loop.time()):
            loop.call_at(at, self._to_client, payload, client)

    def _to_client(self, data: bytes, client: Address) -> None:
        if self._front is not None:
            with contextlib.suppress(OSError):
                self._front.sendto(data, client)

    def _open_back(self, client: Address) -> _Back:
        loop = self._loop
        assert loop is not None
        if len(self._backs) >= self.max_clients:
            oldest = next(iter(self._backs))
            self._backs.pop(oldest).close()
        back = _Back(self, client)
        self._backs[client] = back
        self._clients_seen += 1
        log.info("proxy new client", client=_fmt(client), upstream=_fmt(self.upstream))

        async def connect() -> None:
            try:
                await loop.create_datagram_endpoint(lambda: back, remote_addr=self.upstream)
            except OSError as e:
                log.warning(
                    "proxy cannot reach upstream", upstream=str(self.upstream), error=str(e)
                )
                back.close()

        task = loop.create_task(connect())
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        return back


def _fmt(addr: Address) -> str:
    return f"{addr[0]}:{addr[1]}"


# ---------------------------------------------------------------------- CLI


def _pair(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number or C2S,S2C") from None
    if len(values) == 1:
        return values[0], values[0]
    if len(values) == 2:
        return values[0], values[1]
    raise argparse.ArgumentTypeError(f"{text!r}: give one value or two as C2S,S2C")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m protocol.faultproxy",
        description="Fault-injecting UDP proxy for the MAS-RCS link (drop, delay, jitter, "
        "duplicate, reorder, corrupt; seeded). Values: one for both directions or C2S,S2C.",
    )
    p.add_argument("--listen", required=True, help="HOST:PORT the RCS sends to")
    p.add_argument("--upstream", required=True, help="HOST:PORT of the MAS")
    p.add_argument("--drop", type=_pair, default=(0.0, 0.0), help="loss probability")
    p.add_argument("--delay-ms", type=_pair, default=(0.0, 0.0), help="one-way delay")
    p.add_argument("--jitter-ms", type=_pair, default=(0.0, 0.0), help="uniform +/- jitter")
    p.add_argument("--duplicate", type=_pair, default=(0.0, 0.0), help="duplication probability")
    p.add_argument("--reorder", type=_pair, default=(0.0, 0.0), help="probability of holding back")
    p.add_argument(
        "--reorder-ms", type=_pair, default=(20.0, 20.0), help="extra hold for a reordered one"
    )
    p.add_argument("--corrupt", type=_pair, default=(0.0, 0.0), help="bit-flip probability")
    p.add_argument("--seed", type=int, default=1, help="random seed (same seed, same faults)")
    p.add_argument("--duration-s", type=float, help="stop after this long (default: until Ctrl-C)")
    add_log_format(p)
    return p


def configs_from_args(args: argparse.Namespace) -> tuple[FaultConfig, FaultConfig]:
    """The per-direction configs; raises ValueError naming the option on a bad value."""
    out = []
    for i, direction in enumerate(("client->server", "server->client")):
        try:
            out.append(
                FaultConfig(
                    drop=args.drop[i],
                    delay_s=args.delay_ms[i] / 1000,
                    jitter_s=args.jitter_ms[i] / 1000,
                    duplicate=args.duplicate[i],
                    reorder=args.reorder[i],
                    reorder_s=args.reorder_ms[i] / 1000,
                    corrupt=args.corrupt[i],
                )
            )
        except ValueError as e:
            name = str(e).split(":")[0]
            opt = {"delay_s": "delay-ms", "jitter_s": "jitter-ms", "reorder_s": "reorder-ms"}
            raise ValueError(f"--{opt.get(name, name)} ({direction}): {e}") from None
    return out[0], out[1]


async def _serve(
    listen: tuple[str, int], upstream: tuple[str, int], proxy: FaultProxy, duration_s: float | None
) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    bound = await proxy.start(listen)
    log.info("fault proxy running", listen=_fmt(bound), upstream=_fmt(upstream))
    try:
        if duration_s is None:
            await stop.wait()
        else:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), duration_s)
    finally:
        proxy.close()


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    configure(args.log_format, args.log_level)
    try:
        listen = parse_hostport(args.listen, what="--listen")
        upstream = parse_hostport(args.upstream, what="--upstream")
        c2s_cfg, s2c_cfg = configs_from_args(args)
    except ValueError as e:
        parser.error(str(e))
    if args.duration_s is not None and not args.duration_s > 0:
        parser.error("--duration-s must be positive")
    c2s, s2c = directional_models(c2s_cfg, s2c_cfg, args.seed)
    proxy = FaultProxy(upstream, c2s, s2c)
    try:
        asyncio.run(_serve(listen, upstream, proxy, args.duration_s))
    except OSError as e:
        print(
            f"faultproxy: error: cannot listen on {args.listen}: {e.strerror or e}", file=sys.stderr
        )
        return 2
    except KeyboardInterrupt:
        pass
    print(json.dumps(proxy.counts()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
