"""The asyncio adapter and the fault proxy over real loopback UDP (127.0.0.1, ephemeral ports)."""

from __future__ import annotations

import asyncio
import json
import socket
import subprocess
import sys

import pytest

from common.cli import UsageError
from protocol.events import ConnectionLost, Event, MessageReceived
from protocol.faultproxy import FaultProxy
from protocol.faults import FaultConfig, directional_models
from protocol.link import LinkConfig
from protocol.messages import Command, CommandFlag, Telemetry
from protocol.udp import LinkEndpoint, open_client, open_server, wait_established

PSK = bytes(range(32))
FAST = LinkConfig(cycle_period_s=0.05, lost_after_cycles=6, heartbeat_interval_s=0.05)
LOCAL = ("127.0.0.1", 0)


def messages(q: asyncio.Queue[Event]) -> list[MessageReceived]:
    out = []
    while not q.empty():
        e = q.get_nowait()
        if isinstance(e, MessageReceived):
            out.append(e)
    return out


async def exchange(client: LinkEndpoint, server: LinkEndpoint, seconds: float) -> tuple[int, int]:
    sent_c = sent_t = 0
    loop = asyncio.get_running_loop()
    end = loop.time() + seconds
    k = 0
    while loop.time() < end:
        k += 1
        if client.send(Command(0.2, 0.0, flags=CommandFlag.DEADMAN, terrain_cycle=k)) is not None:
            sent_c += 1
        if k % 2 == 0 and server.send(Telemetry(cycle=k)) is not None:
            sent_t += 1
        await asyncio.sleep(0.02)
    await asyncio.sleep(0.1)  # let the last ones arrive
    return sent_c, sent_t


async def test_loopback_exchange_through_fault_proxy() -> None:
    """Through the proxy (loss, dup, reorder, corruption) commands and telemetry flow both ways."""
    s_q: asyncio.Queue[Event] = asyncio.Queue()
    c_q: asyncio.Queue[Event] = asyncio.Queue()
    server = await open_server(PSK, LOCAL, FAST, queue=s_q)
    cfg = FaultConfig(
        drop=0.1, delay_s=0.003, jitter_s=0.002, duplicate=0.1, reorder=0.1, corrupt=0.05
    )
    c2s, s2c = directional_models(cfg, cfg, seed=1)
    proxy = FaultProxy(server.local_address[:2], c2s, s2c)
    proxy_addr = await proxy.start(LOCAL)
    client = await open_client(PSK, proxy_addr[:2], FAST, queue=c_q)
    try:
        assert await wait_established(client, 5.0)
        assert await wait_established(server, 5.0)
        sent_c, sent_t = await exchange(client, server, 1.0)
        at_server, at_client = messages(s_q), messages(c_q)
        assert len(at_server) >= 0.6 * sent_c and len(at_client) >= 0.6 * sent_t
        assert len({e.seq for e in at_server}) == len(at_server)  # duplicates removed
        assert all(isinstance(e.message, Command) for e in at_server)
        counts = proxy.counts()
        assert counts["c2s"]["dropped"] > 0 and counts["c2s"]["duplicated"] > 0
        assert counts["clients"] == 1  # one upstream socket for the one RCS
        st = server.stats()
        assert st.rejected.get("replay", 0) > 0 and "internal_error" not in st.rejected
        rtt = client.stats().rtt_p50_s
        assert rtt is not None and rtt < 0.5
    finally:
        client.close()
        proxy.close()
        server.close()


async def test_garbage_on_the_socket_does_not_hurt() -> None:
    """Random datagrams sent straight to the MAS socket are counted; the session carries on."""
    s_q: asyncio.Queue[Event] = asyncio.Queue()
    server = await open_server(PSK, LOCAL, FAST, queue=s_q)
    client = await open_client(PSK, server.local_address[:2], FAST)
    try:
        assert await wait_established(server, 5.0)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for i in range(200):
                sock.sendto(bytes([1, i % 9]) + bytes(range(i % 150)), server.local_address[:2])
            sock.sendto(b"x" * 1500, server.local_address[:2])
        await asyncio.sleep(0.2)
        st = server.stats()
        assert st.rejected_total >= 200 and st.rejected.get("oversize", 0) == 1
        assert "internal_error" not in st.rejected
        client.send(Command(0.1, 0.0))
        await asyncio.sleep(0.1)
        assert [type(e.message) for e in messages(s_q)] == [Command]
    finally:
        client.close()
        server.close()


async def test_client_reports_loss_when_mas_goes_away() -> None:
    """When the MAS stops, the RCS reports ConnectionLost within lost_after_s (generous bound)."""
    c_q: asyncio.Queue[Event] = asyncio.Queue()
    server = await open_server(PSK, LOCAL, FAST)
    client = await open_client(PSK, server.local_address[:2], FAST, queue=c_q)
    try:
        assert await wait_established(client, 5.0)
        server.close()
        event = None
        deadline = asyncio.get_running_loop().time() + FAST.lost_after_s + 1.0
        while event is None and asyncio.get_running_loop().time() < deadline:
            e = await asyncio.wait_for(c_q.get(), timeout=FAST.lost_after_s + 1.0)
            event = e if isinstance(e, ConnectionLost) else None
        assert isinstance(event, ConnectionLost)
        assert client.send(Command(0.1, 0.0)) is None
    finally:
        client.close()


async def test_callback_errors_are_contained() -> None:
    """A raising event callback is logged and counted; the link and its timer keep working."""

    def bad(_e: Event) -> None:
        raise RuntimeError("application bug")

    server = await open_server(PSK, LOCAL, FAST, on_event=bad)
    client = await open_client(PSK, server.local_address[:2], FAST)
    try:
        assert await wait_established(client, 5.0)
        await asyncio.sleep(FAST.lost_after_s + 0.2)  # past a loss timeout: heartbeats still run
        assert server.callback_errors >= 1
        assert server.link.state.value == client.link.state.value == "established"
    finally:
        client.close()
        server.close()


async def test_port_in_use_is_a_usage_error() -> None:
    """Listening on a taken port raises a one-line UsageError saying what to do."""
    server = await open_server(PSK, LOCAL, FAST)
    try:
        with pytest.raises(UsageError, match="another process uses that port"):
            await open_server(PSK, server.local_address[:2], FAST)
    finally:
        server.close()


def test_faultproxy_cli_runs_and_prints_counts() -> None:
    """`python -m protocol.faultproxy ... --duration-s` exits 0 and prints per-direction counts."""
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "protocol.faultproxy",
            "--listen",
            "127.0.0.1:0",
            "--upstream",
            "127.0.0.1:9",
            "--drop",
            "0.2",
            "--delay-ms",
            "20",
            "--jitter-ms",
            "5",
            "--duplicate",
            "0.05",
            "--reorder",
            "0.05",
            "--corrupt",
            "0.01,0",
            "--seed",
            "1",
            "--duration-s",
            "0.3",
            "--log-format",
            "json",
        ],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(counts) == {"c2s", "s2c", "clients"} and counts["c2s"]["seen"] == 0


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--drop", "1.5"], "--drop (client->server)"),
        (["--delay-ms", "-3"], "--delay-ms"),
        (["--drop", "0.1,0.2,0.3"], "C2S,S2C"),
        (["--listen", "nonsense"], "HOST:PORT"),
    ],
)
def test_faultproxy_cli_bad_values(args: list[str], fragment: str) -> None:
    """Bad option values exit 2 with a one-line message naming the option."""
    base = ["--listen", "127.0.0.1:0", "--upstream", "127.0.0.1:9"]
    out = subprocess.run(
        [sys.executable, "-m", "protocol.faultproxy", *base, *args],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert out.returncode == 2
    assert fragment in out.stderr
