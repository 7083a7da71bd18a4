"""The sans-IO link: handshake, message flow, timers, replays and session replacement."""

from __future__ import annotations

import math
from collections.abc import Sequence

import msgpack  # type: ignore[import-untyped]
import pytest

from protocol import auth, codec
from protocol.errors import EncodeError, ProtocolUsageError
from protocol.events import Connected, ConnectionLost, MessageReceived
from protocol.faults import FaultConfig, FaultModel
from protocol.link import Link, LinkConfig, LinkState, Role
from protocol.messages import (
    ClientHello,
    Command,
    CommandFlag,
    EStop,
    EStopReason,
    MsgType,
    Telemetry,
)
from protocol.virtualnet import SERVER_ADDR, drain
from tests.protocol.helpers import (
    OTHER_PSK,
    PSK,
    Router,
    Tap,
    connect,
    make_net,
    msg_type,
    seeded_bytes,
    session_of,
    state_of,
)

ADDR_A = ("10.0.0.2", 40000)
ADDR_B = ("10.0.0.3", 40001)


def received(events: Sequence[object]) -> list[MessageReceived]:
    return [e for e in events if isinstance(e, MessageReceived)]


def test_handshake_establishes_both_sides() -> None:
    """Hello, server hello, confirm: both sides report Connected with the same session id."""
    net = make_net()
    assert state_of(net.client) is LinkState.CONNECTING
    c_events, s_events = connect(net)
    assert [type(e) for e in c_events] == [Connected]
    assert [type(e) for e in s_events] == [Connected]
    c, s = c_events[0], s_events[0]
    assert isinstance(c, Connected) and isinstance(s, Connected)
    assert c.session_id == s.session_id == net.client.session_id == net.server.session_id
    assert c.replaced_session_id is None and s.replaced_session_id is None
    assert s.peer == net.client_addr and c.peer == SERVER_ADDR
    assert net.client.stats().sessions == net.server.stats().sessions == 1


def test_application_messages_flow_with_sequence_numbers() -> None:
    """Commands reach the MAS and Telemetry the RCS, each with its sequence, newest=True."""
    net = make_net()
    connect(net)
    seq1 = net.client.send(Command(0.5, 0.1, flags=CommandFlag.DEADMAN), net.now)
    seq2 = net.client.send(Command(0.6, 0.1, flags=CommandFlag.DEADMAN), net.now)
    tseq = net.server.send(Telemetry(cycle=7, v_mps=0.4), net.now)
    net.run_until(net.now + 0.01)
    got = received(drain(net.server))
    assert [e.seq for e in got] == [seq1, seq2] and seq2 == (seq1 or 0) + 1
    assert all(e.newest for e in got)
    assert isinstance(got[1].message, Command) and got[1].message.v_mps == pytest.approx(0.6)
    tel = received(drain(net.client))
    assert len(tel) == 1 and tel[0].seq == tseq
    assert isinstance(tel[0].message, Telemetry) and tel[0].message.cycle == 7


def test_estop_both_directions() -> None:
    """EStop is an application message either side may send."""
    net = make_net()
    connect(net)
    net.client.send(EStop(EStopReason.OPERATOR), net.now)
    net.server.send(EStop(EStopReason.ROBOT), net.now)
    net.run_until(net.now + 0.01)
    assert [e.message for e in received(drain(net.server))] == [EStop(EStopReason.OPERATOR)]
    assert [e.message for e in received(drain(net.client))] == [EStop(EStopReason.ROBOT)]


def test_send_without_session_is_refused_and_counted() -> None:
    """Before the handshake completes nothing is sent: send() returns None and counts it."""
    net = make_net()
    assert net.client.send(Command(0.5, 0.0), 0.0) is None
    assert net.server.send(Telemetry(), 0.0) is None
    assert net.client.stats().unsent == 1 and net.server.stats().unsent == 1
    assert net.client.datagrams_to_send(0.0) == []


def test_local_misuse_raises() -> None:
    """Wrong-role sends, double connect, a missing peer and bad PSKs raise at once."""
    net = make_net()
    with pytest.raises(ProtocolUsageError):
        net.server.send(Command(), 0.0)
    with pytest.raises(ProtocolUsageError):
        net.client.send(Telemetry(), 0.0)
    with pytest.raises(ProtocolUsageError):
        net.client.send(ClientHello(b"x" * 16), 0.0)  # type: ignore[arg-type]
    with pytest.raises(ProtocolUsageError):
        net.server.connect(0.0)
    net.client.connect(0.0)
    with pytest.raises(ProtocolUsageError):
        net.client.connect(0.0)
    with pytest.raises(ProtocolUsageError):
        Link(Role.CLIENT, PSK)
    with pytest.raises(ValueError, match="32 bytes"):
        Link.server(b"short")


def test_encode_error_raises_and_keeps_sequence() -> None:
    """An out-of-range command raises EncodeError and does not use up a sequence number."""
    net = make_net()
    connect(net)
    first = net.client.send(Command(0.1, 0.0), net.now)
    with pytest.raises(EncodeError, match="v_mps"):
        net.client.send(Command(math.nan, 0.0), net.now)
    assert net.client.send(Command(0.2, 0.0), net.now) == (first or 0) + 1


def test_heartbeats_keep_an_idle_link_alive() -> None:
    """With no application traffic for 10 s, heartbeats keep both sides established."""
    net = make_net()
    connect(net)
    net.run_until(10.0)
    assert state_of(net.client) is LinkState.ESTABLISHED
    assert state_of(net.server) is LinkState.ESTABLISHED
    assert not [e for e in drain(net.client) + drain(net.server) if isinstance(e, ConnectionLost)]
    assert net.client.stats().sent >= 90 and net.server.stats().sent >= 90  # ~every 0.1 s
    assert net.client.stats().rtt_samples > 10  # heartbeats carry echoes too


def test_lost_after_silence_then_client_rehandshakes() -> None:
    """A 2 s outage: both sides go LOST after N*T_s, the client re-handshakes a new session."""
    cfg = LinkConfig(cycle_period_s=0.1, lost_after_cycles=5)
    c2s, s2c = FaultModel(), FaultModel()
    net = make_net(config=cfg, c2s=c2s, s2c=s2c)
    connect(net)
    old = net.client.session_id
    net.run_until(1.0)
    c2s.blackout(3.0)
    s2c.blackout(3.0)
    net.run_until(1.0 + cfg.lost_after_s + 0.15)
    assert state_of(net.client) is LinkState.LOST and state_of(net.server) is LinkState.LOST
    lost_c = [e for e in drain(net.client) if isinstance(e, ConnectionLost)]
    lost_s = [e for e in drain(net.server) if isinstance(e, ConnectionLost)]
    assert len(lost_c) == len(lost_s) == 1 and lost_c[0].session_id == old
    assert lost_s[0].silent_s >= cfg.lost_after_s
    assert net.client.send(Command(0.5, 0.0), net.now) is None  # nothing moves without a link
    net.run_until(3.0 + cfg.handshake_retry_max_s + 0.2)
    assert (
        state_of(net.client) is LinkState.ESTABLISHED
        and state_of(net.server) is LinkState.ESTABLISHED
    )
    assert net.client.session_id == net.server.session_id != old
    conn = [e for e in drain(net.server) if isinstance(e, Connected)]
    assert len(conn) == 1 and conn[0].replaced_session_id is None
    assert net.client.stats().links_lost == 1


def test_replay_within_session_rejected() -> None:
    """Every recorded client datagram replayed to the server is rejected as a replay."""
    tap = Tap()
    net = make_net(c2s=tap)
    connect(net)
    for v in (0.1, 0.2, 0.3):
        net.client.send(Command(v, 0.0), net.now)
    net.run_until(net.now + 0.01)
    drain(net.server)
    before = net.server.stats()
    for d in tap.seen:
        net.server.receive_datagram(d, net.client_addr, net.now)
    after = net.server.stats()
    assert drain(net.server) == []
    assert after.accepted == before.accepted
    assert after.rejected.get("replay", 0) - before.rejected.get("replay", 0) == len(tap.seen)


def test_counter_below_window_is_too_old() -> None:
    """A datagram more than 64 counters behind the newest is rejected as too old."""
    tap = Tap()
    net = make_net(c2s=tap)
    connect(net)
    for i in range(70):
        net.client.send(Command(0.01 * i, 0.0), net.now)
    net.run_until(net.now + 0.01)
    first_command = next(d for d in tap.seen if msg_type(d) is MsgType.COMMAND)
    net.server.receive_datagram(first_command, net.client_addr, net.now)
    assert net.server.stats().rejected == {"too_old": 1}


def test_reordered_command_is_delivered_but_not_newest() -> None:
    """An older command arriving late is delivered once with newest=False (the MAS ignores it)."""
    net = make_net()
    connect(net)
    net.run_until(0.5)
    drain(net.server)
    s1 = net.client.send(Command(0.1, 0.0), net.now)
    s2 = net.client.send(Command(0.2, 0.0), net.now)
    (d1, _), (d2, _) = net.client.datagrams_to_send(net.now)
    net.server.receive_datagram(d2, net.client_addr, net.now)
    net.server.receive_datagram(d1, net.client_addr, net.now)
    net.server.receive_datagram(d1, net.client_addr, net.now)
    got = received(drain(net.server))
    assert [(e.seq, e.newest) for e in got] == [(s2, True), (s1, False)]
    assert net.server.stats().reordered == 1
    assert net.server.stats().rejected == {"replay": 1}


def test_previous_session_datagrams_rejected_after_rehandshake() -> None:
    """After a re-handshake, every datagram of the old session fails (its keys are gone)."""
    tap = Tap()
    net = make_net(c2s=tap)
    connect(net)
    net.client.send(Command(0.3, 0.0), net.now)
    net.run_until(1.0)
    old_session = net.server.session_id
    old = [d for d in tap.seen if session_of(d) == old_session]
    net.client.rehandshake(net.now)
    net.run_until(1.5)
    assert net.server.session_id != old_session and net.client.session_id == net.server.session_id
    drain(net.server)
    before = net.server.stats().rejected.get("unknown_session", 0)
    for d in old:
        net.server.receive_datagram(d, net.client_addr, net.now)
    assert net.server.stats().rejected["unknown_session"] - before == len(old)
    assert drain(net.server) == []


def test_rehandshake_keeps_old_session_until_confirmed() -> None:
    """While the new session's confirmation is blocked, commands keep flowing in the old one."""
    tap = Tap()
    net = make_net(c2s=tap)
    connect(net)
    old = net.server.session_id
    tap.drop = lambda d: msg_type(d) is MsgType.CLIENT_CONFIRM
    net.client.rehandshake(net.now)
    seqs = []
    t = net.now
    for _ in range(20):  # 1 s of commands at 20 Hz
        t += 0.05
        net.run_until(t)
        seqs.append(net.client.send(Command(0.2, 0.0), t))
    net.run_until(t + 0.001)
    assert None not in seqs
    assert net.server.session_id == old and net.client.session_id == old
    assert len(received(drain(net.server))) == 20
    tap.drop = lambda d: False
    net.run_until(t + 3.0)
    assert net.server.session_id == net.client.session_id != old
    s_conn = [e for e in drain(net.server) if isinstance(e, Connected)]
    assert s_conn[-1].replaced_session_id == old
    assert not [e for e in drain(net.client) if isinstance(e, ConnectionLost)]


def test_forged_client_cannot_connect() -> None:
    """A client with the wrong PSK never establishes; the server counts bad tags."""
    net = make_net(client_psk=OTHER_PSK)
    net.client.connect(0.0)
    net.run_until(5.0)
    assert (
        state_of(net.client) is LinkState.CONNECTING
        and state_of(net.server) is LinkState.CONNECTING
    )
    assert net.server.stats().rejected["bad_tag"] >= 3
    assert drain(net.server) == []


def test_replayed_old_hello_cannot_disturb_live_session() -> None:
    """A hello and confirm recorded from an earlier MAS boot, replayed now, change nothing."""
    # Record a complete handshake between the same RCS key and an earlier MAS instance.
    old_tap = Tap()
    old_net = make_net(c2s=old_tap, seed=7)
    connect(old_net)
    recorded = list(old_tap.seen)
    # The live system: a new MAS instance with the same PSK, established with an operator.
    net = make_net(seed=8)
    connect(net)
    live = net.server.session_id
    attacker = ("10.6.6.6", 6666)
    for d in recorded:
        net.server.receive_datagram(d, attacker, net.now)
    answers = net.server.datagrams_to_send(net.now)
    assert [msg_type(d) for d, _ in answers] == [MsgType.SERVER_HELLO]  # cannot tell yet
    assert net.server.session_id == live and net.server.peer == net.client_addr
    assert drain(net.server) == []
    net.client.send(Command(0.4, 0.0), net.now)
    net.run_until(net.now + 6.0)  # past the pending handshake's expiry
    assert net.server.session_id == live
    assert len(received(drain(net.server))) == 1
    assert net.server.stats().rejected.get("unknown_session", 0) >= 1


def test_replayed_server_hello_rejected_by_client() -> None:
    """A server hello for a nonce the client no longer waits for is rejected as unexpected."""
    tap = Tap()
    net = make_net(s2c=tap)
    connect(net)
    hello = next(d for d in tap.seen if msg_type(d) is MsgType.SERVER_HELLO)
    net.client.receive_datagram(hello, SERVER_ADDR, net.now)
    assert net.client.stats().rejected == {"unexpected": 1}


def test_new_operator_replaces_session_only_after_confirmation() -> None:
    """A second RCS takes over the MAS only when its confirmation verifies; then A is locked out."""
    server = Link.server(PSK, random_bytes=seeded_bytes(1))
    a = Link.client(PSK, SERVER_ADDR, random_bytes=seeded_bytes(2))
    b = Link.client(PSK, SERVER_ADDR, random_bytes=seeded_bytes(3))
    router = Router(server, {ADDR_A: a, ADDR_B: b})
    a.connect(0.0)
    router.pump(0.0)
    session_a = server.session_id
    drain(server)
    router.hold = lambda d, src: src == ADDR_B and msg_type(d) is MsgType.CLIENT_CONFIRM
    b.connect(0.1)
    router.pump(0.1)
    assert router.held and server.session_id == session_a  # B's confirm not yet delivered
    a.send(Command(0.3, 0.0), 0.15)
    router.pump(0.15)
    assert [e.peer for e in received(drain(server))] == [ADDR_A]
    confirm, src = router.held.pop()
    server.receive_datagram(confirm, src, 0.2)
    conn = [e for e in drain(server) if isinstance(e, Connected)]
    assert len(conn) == 1 and conn[0].replaced_session_id == session_a and conn[0].peer == ADDR_B
    router.pump(0.2)
    assert state_of(b) is LinkState.ESTABLISHED and server.peer == ADDR_B
    a.send(Command(0.3, 0.0), 0.25)
    router.pump(0.25)
    assert drain(server) == [] and server.stats().rejected["unknown_session"] >= 1


def test_server_follows_operator_address_change() -> None:
    """Newer authenticated datagrams from a new address move the replies; replays do not."""
    server = Link.server(PSK, random_bytes=seeded_bytes(1))
    client = Link.client(PSK, SERVER_ADDR, random_bytes=seeded_bytes(2))
    client.connect(0.0)
    Router(server, {ADDR_A: client}).pump(0.0)
    assert server.peer == ADDR_A
    client.send(Command(0.1, 0.0), 0.1)
    ((d, _),) = client.datagrams_to_send(0.1)
    server.receive_datagram(d, ADDR_B, 0.1)  # the operator station's address changed
    server.send(Telemetry(cycle=1), 0.12)
    assert [dst for _, dst in server.datagrams_to_send(0.12)] == [ADDR_B]
    server.receive_datagram(d, ("10.6.6.6", 1), 0.13)  # an attacker replays it elsewhere
    assert server.peer == ADDR_B and server.stats().rejected == {"replay": 1}


def test_rtt_from_echoes_subtracts_hold_time() -> None:
    """With 20 ms each way and both sides sending on their own timers, RTT reads 40 ms."""
    cfg = FaultConfig(delay_s=0.02)
    net = make_net(c2s=FaultModel(cfg), s2c=FaultModel(cfg, seed=1))
    connect(net)
    t = net.now
    for i in range(100):
        t += 0.05
        net.run_until(t)
        net.client.send(Command(0.1, 0.0), t)
        if i % 2:
            net.server.send(Telemetry(cycle=i), t)
    for link in (net.client, net.server):
        st = link.stats()
        assert st.rtt_samples > 40
        assert st.rtt_p50_s == pytest.approx(0.04, abs=2e-6)
        assert st.rtt_p99_s == pytest.approx(0.04, abs=2e-6)


def test_loss_counted_from_counter_gaps() -> None:
    """Datagrams dropped in a session show up as exactly that many lost at the receiver."""
    tap = Tap()
    net = make_net(c2s=tap)
    connect(net)
    counter = iter(range(10_000))
    tap.drop = lambda d: msg_type(d) is MsgType.COMMAND and next(counter) % 3 == 0
    for _ in range(30):
        net.client.send(Command(0.1, 0.0), net.now)
    net.run_until(net.now + 0.001)
    tap.drop = lambda d: False
    net.run_until(net.now + 1.0)  # heartbeats after the gaps close them
    assert len(tap.dropped) == 10
    assert net.server.stats().lost == 10
    assert len(received(drain(net.server))) == 20


def test_garbage_is_counted_never_raised() -> None:
    """Oversize, short, wrong-version and wrong-direction datagrams are counted by reason."""
    net = make_net()
    connect(net)
    net.client.send(Command(0.1, 0.0), net.now)
    own = net.client.datagrams_to_send(net.now)[0][0]
    s = net.server
    for d in (b"\x01" * 201, b"", b"\x01\x06", b"\x09" + own[1:]):
        s.receive_datagram(d, ("1.2.3.4", 5), net.now)
    net.client.receive_datagram(own, SERVER_ADDR, net.now)  # its own command back
    assert s.stats().rejected == {"oversize": 1, "too_short": 2, "bad_version": 1}
    assert net.client.stats().rejected == {"wrong_direction": 1}
    assert s.stats().received - s.stats().accepted >= 4


def test_authenticated_but_invalid_bodies_are_counted() -> None:
    """A peer holding the keys but sending NaN, out-of-range or junk bodies is dropped by reason."""
    net = make_net()
    connect(net)
    sess = net.client._current  # the keys, as a buggy but authenticated sender would hold them
    assert sess is not None

    def forge(body: bytes) -> bytes:
        sess.tx_counter += 1
        header = codec.HEADER.pack(codec.VERSION, MsgType.COMMAND, sess.id, sess.tx_counter)
        return auth.seal(sess.tx_key, header + body)

    def pack(values: list[object]) -> bytes:
        out: bytes = msgpack.packb(values, use_single_float=True)
        return out

    bodies = [
        pack([math.nan, 0.0, 3, 0, 0, [0, 0]]),
        pack([25.0, 0.0, 3, 0, 0, [0, 0]]),
        pack([1, 2, 3]),
        b"\xc1",
    ]
    for body in bodies:
        net.server.receive_datagram(forge(body), net.client_addr, net.now)
    assert net.server.stats().rejected == {"non_finite": 1, "out_of_range": 1, "malformed": 2}
    assert received(drain(net.server)) == []
    net.client.send(Command(0.1, 0.0), net.now)  # the link carries on with valid traffic
    net.run_until(net.now + 0.01)
    assert len(received(drain(net.server))) == 1


def test_close_forgets_keys() -> None:
    """After close() every datagram is rejected as closed and nothing can be sent."""
    tap = Tap()
    net = make_net(c2s=tap)
    connect(net)
    net.server.close()
    for d in tap.seen:
        net.server.receive_datagram(d, net.client_addr, net.now)
    assert net.server.stats().rejected == {"closed": len(tap.seen)}
    assert net.server.send(Telemetry(), net.now) is None
    assert state_of(net.server) is LinkState.CLOSED and net.server.get_timer() is None
