"""Two in-memory endpoints through loss, duplication, reordering, delay and corruption."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, cast

from protocol import codec
from protocol.events import Connected, ConnectionLost, MessageReceived
from protocol.faults import FaultConfig, directional_models
from protocol.link import LinkConfig, LinkState
from protocol.messages import MESSAGE_TYPES, Command, CommandFlag, Echo, Telemetry
from protocol.virtualnet import VirtualNetwork, drain
from tests.protocol.helpers import make_net, state_of

BAD_LINK = FaultConfig(
    drop=0.2,
    delay_s=0.02,
    jitter_s=0.005,
    duplicate=0.05,
    reorder=0.05,
    reorder_s=0.12,
    corrupt=0.01,
)


@dataclass
class Log:
    """What each application saw, plus what its peer sent, for checking delivery."""

    sent_commands: dict[int, Command] = field(default_factory=dict)
    sent_telemetry: dict[int, Telemetry] = field(default_factory=dict)
    at_server: list[MessageReceived] = field(default_factory=list)
    at_client: list[MessageReceived] = field(default_factory=list)
    lost: list[ConnectionLost] = field(default_factory=list)
    connected: list[Connected] = field(default_factory=list)


def drive(net: VirtualNetwork, until: float, log: Log) -> None:
    """RCS sends a command every T_s/2, MAS telemetry every T_s, in virtual time."""
    t = net.now
    k = 0
    while t < until - 1e-9:
        t = round(t + 0.05, 6)
        net.run_until(t)
        k += 1
        cmd = Command(0.01 * (k % 50), 0.0, flags=CommandFlag.DEADMAN, terrain_cycle=k)
        if (seq := net.client.send(cmd, t)) is not None:
            log.sent_commands[seq] = cmd
        if k % 2 == 0:
            tel = Telemetry(cycle=k // 2, mas_time_s=t, v_mps=0.01 * (k % 40))
            if (seq := net.server.send(tel, t)) is not None:
                log.sent_telemetry[seq] = tel
        for side, sink in ((net.server, log.at_server), (net.client, log.at_client)):
            for e in drain(side):
                if isinstance(e, MessageReceived):
                    sink.append(e)
                elif isinstance(e, ConnectionLost):
                    log.lost.append(e)
                else:
                    log.connected.append(e)


def test_commands_and_telemetry_survive_a_bad_link() -> None:
    """At 20% loss, 5% dup/reorder, 1% corruption for 60 s: the link holds and nothing is forged."""
    c2s, s2c = directional_models(BAD_LINK, BAD_LINK, seed=11)
    net = make_net(c2s=c2s, s2c=s2c, seed=11)
    net.client.connect(0.0)
    log = Log()
    drive(net, 60.0, log)
    assert log.lost == [] and state_of(net.client) is LinkState.ESTABLISHED
    # Every delivered message is exactly one that was sent with that sequence (none forged or
    # corrupted), and no sequence is delivered twice despite duplicates.
    for got, sent in ((log.at_server, log.sent_commands), (log.at_client, log.sent_telemetry)):
        seqs = [e.seq for e in got]
        assert len(seqs) == len(set(seqs))
        for e in got:
            assert replace(cast(Any, e.message), echo=Echo()) == _wire(sent[e.seq])
        # the actuator view: the sequence of newest=True messages only ever increases
        newest = [e.seq for e in got if e.newest]
        assert newest == sorted(newest)
        assert 0.7 * len(sent) <= len(got) <= len(sent)
    s = net.server.stats()
    assert s.rejected.get("replay", 0) > 0  # duplicates
    assert s.rejected.get("bad_tag", 0) + s.rejected.get("bad_version", 0) > 0  # corruption
    assert s.rejected.get("internal_error", 0) == 0
    assert s.reordered > 0 and s.lost > 0
    assert abs(s.lost - c2s.counts().dropped) < 0.1 * c2s.counts().dropped + 5
    assert s.rtt_p50_s is not None and 0.03 <= s.rtt_p50_s <= 0.06


def _wire(m: Command | Telemetry) -> Any:
    """The message as the receiver sees it (quantised), apart from the echo the link stamps."""
    return codec.decode_body(MESSAGE_TYPES[type(m)], codec.encode_body(m))


def test_state_machine_connecting_established_lost_rehandshake() -> None:
    """connecting -> established -> lost on a 3 s outage -> established again via a new handshake."""
    cfg = LinkConfig(cycle_period_s=0.1, lost_after_cycles=10)
    mild = FaultConfig(drop=0.1, delay_s=0.01, jitter_s=0.003)
    c2s, s2c = directional_models(mild, mild, seed=3)
    net = make_net(config=cfg, c2s=c2s, s2c=s2c, seed=3)
    assert state_of(net.client) is LinkState.CONNECTING
    net.client.connect(0.0)
    log = Log()
    drive(net, 5.0, log)
    assert state_of(net.client) is LinkState.ESTABLISHED and len(log.connected) == 2
    first = net.client.session_id
    c2s.blackout(8.0)
    s2c.blackout(8.0)
    drive(net, 5.0 + cfg.lost_after_s + 0.3, log)
    assert state_of(net.client) is LinkState.LOST and state_of(net.server) is LinkState.LOST
    assert len(log.lost) == 2
    drive(net, 8.0 + cfg.handshake_retry_max_s + 1.0, log)
    assert (
        state_of(net.client) is LinkState.ESTABLISHED
        and state_of(net.server) is LinkState.ESTABLISHED
    )
    assert net.client.session_id == net.server.session_id != first
    assert len(log.connected) == 4
    n = len(log.at_server)
    drive(net, net.now + 2.0, log)
    assert len(log.at_server) > n + 20  # commands flow again


def test_handshake_completes_through_heavy_loss() -> None:
    """At 50% loss each way the client still connects within 15 s (retries with backoff)."""
    heavy = FaultConfig(drop=0.5, delay_s=0.03, jitter_s=0.01)
    for seed in range(5):
        c2s, s2c = directional_models(heavy, heavy, seed=seed)
        net = make_net(c2s=c2s, s2c=s2c, seed=seed)
        net.client.connect(0.0)
        net.run_until(15.0)
        assert net.server.stats().sessions >= 1, seed
        assert net.client.stats().sessions >= 1, seed


def test_long_delay_handshake() -> None:
    """A 400 ms one-way delay (longer than the first retry) still establishes one session."""
    slow = FaultConfig(delay_s=0.4)
    c2s, s2c = directional_models(slow, slow, seed=1)
    net = make_net(c2s=c2s, s2c=s2c)
    net.client.connect(0.0)
    net.run_until(5.0)
    assert (
        state_of(net.client) is LinkState.ESTABLISHED
        and state_of(net.server) is LinkState.ESTABLISHED
    )
    assert net.client.session_id == net.server.session_id
