"""Alarms, the eq 1 timing budget and the envelope's interventions (rcs.daemon.status)."""

import math

from protocol.messages import Envelope, FaultFlag, Telemetry
from rcs.daemon.status import REENABLE_HINTS, Alarm, BudgetCheck, StatusTracker, alarm_changes
from rcs.supervisor import Intent, Measured, Mode, Supervisor
from tests.daemon_rcs.fake_mas import FLAT
from vehicle import VehicleParams


def alarms(tr: StatusTracker, **kw: object) -> list[Alarm]:
    args: dict[str, object] = dict(
        link_established=True,
        ever_connected=True,
        connecting_s=0.0,
        peer="127.0.0.1:47800",
        decision=None,
        telemetry=None,
    )
    args.update(kw)
    return tr.alarms(**args)  # type: ignore[arg-type]


def keys(items: list[Alarm]) -> list[str]:
    return [a.key for a in items]


def test_budget_is_eq1_from_ta_and_rtt():
    """T_s > T_a + RTT holds or breaks at the sum; nothing to say before a packet."""
    assert BudgetCheck(0.1, None, None).ok is None
    assert BudgetCheck(0.1, 0.03, 0.002).ok is True
    assert math.isclose(BudgetCheck(0.1, 0.03, 0.002).margin_s or 0.0, 0.068)
    assert BudgetCheck(0.1, 0.09, 0.02).ok is False


def test_repeated_budget_violation_raises_an_alarm_and_a_good_packet_clears_it():
    """Three consecutive packets over budget alarm; one good packet resets the streak."""
    tr = StatusTracker(0.1, budget_violations=3)
    for _ in range(2):
        tr.on_packet(Telemetry(ta_ms=95.0), 0.01)
    assert "timing_budget" not in keys(alarms(tr))
    tr.on_packet(Telemetry(ta_ms=95.0), 0.01)
    assert "timing_budget" in keys(alarms(tr))
    tr.on_packet(Telemetry(ta_ms=5.0), 0.001)
    assert "timing_budget" not in keys(alarms(tr))
    assert tr.budget_broken_packets == 3


def test_link_loss_alarm_says_how_to_re_enable():
    """A lost link is an error alarm whose remedy is the input's re-enable gesture."""
    tr = StatusTracker(0.1, input_kind="joystick")
    (a,) = [x for x in alarms(tr, link_established=False) if x.key == "link_lost"]
    assert a.level == "error"
    assert "release the stick and hold the deadman to re-enable" in a.remedy


def test_no_answer_only_after_the_grace_time():
    """Before the first connection a silent MAS is reported after connect_grace_s only."""
    tr = StatusTracker(0.1, connect_grace_s=2.0)
    kw = dict(link_established=False, ever_connected=False)
    assert keys(alarms(tr, connecting_s=1.0, **kw)) == []
    (a,) = alarms(tr, connecting_s=2.5, **kw)
    assert a.key == "no_answer" and "127.0.0.1:47800" in a.text and "key" in a.remedy


def test_robot_latched_stop_and_sensor_faults_from_telemetry():
    """Telemetry fault bits become alarms; a latched watchdog stop carries the re-enable hint."""
    tr = StatusTracker(0.1, input_kind="keyboard")
    t = Telemetry(
        faults=FaultFlag.WATCHDOG_STOP_LATCHED | FaultFlag.CAMERA_STALE | FaultFlag.IMU_FAULT
    )
    got = {a.key: a for a in alarms(tr, telemetry=t)}
    assert {"robot_stopped", "camera_stale", "imu_fault"} <= set(got)
    assert got["robot_stopped"].remedy == REENABLE_HINTS["keyboard"]
    # worst first
    rank = {"error": 0, "warning": 1, "info": 2}
    levels = [rank[a.level] for a in alarms(tr, telemetry=t)]
    assert levels == sorted(levels)


def test_robot_alarms_are_not_shown_from_a_stale_packet_after_link_loss():
    """After a link loss the old packet's faults are not reported as current."""
    tr = StatusTracker(0.1)
    t = Telemetry(faults=FaultFlag.CAMERA_STALE)
    assert "camera_stale" not in keys(alarms(tr, link_established=False, telemetry=t))


def test_supervisor_stops_become_alarms():
    """A supervisor fault and a terrain timeout are error alarms; the deadman and the wait for
    the first packet are information."""
    sup = Supervisor(Mode.FULL, VehicleParams())
    fault = sup.step(0.1, Intent(math.nan, 0.0), FLAT, Measured())
    assert keys(alarms(StatusTracker(0.1), decision=fault)) == ["supervisor_fault"]
    sup2 = Supervisor(Mode.FULL, VehicleParams())
    timeout = sup2.step(0.1, Intent(0.3, 0.0), None, Measured())
    fresh = StatusTracker(0.1)
    assert [(a.key, a.level) for a in alarms(fresh, decision=timeout)] == [
        ("no_terrain_yet", "info")
    ]  # before the first packet: information, not an alarm
    fresh.on_packet(Telemetry(), 0.001)
    assert keys(alarms(fresh, decision=timeout)) == ["terrain_timeout"]
    sup3 = Supervisor(Mode.FULL, VehicleParams())
    deadman = sup3.step(0.1, Intent(0.0, 0.0, deadman=False), FLAT, Measured())
    (a,) = alarms(StatusTracker(0.1), decision=deadman)
    assert a.key == "deadman" and a.level == "info"


def test_envelope_episodes_count_transitions_and_show_the_clamp():
    """Consecutive packets with an intervention are one episode; the newest clamp is shown."""
    tr = StatusTracker(0.1)
    active = Telemetry(faults=FaultFlag.ENVELOPE_ACTIVE, envelope=Envelope(3, 0.2, 0.1))
    for t in (active, active, Telemetry(), active):
        tr.on_packet(t, 0.001)
    env = tr.envelope
    assert (env.episodes, env.packets, env.active, env.reason) == (2, 3, True, 3)
    (a,) = [x for x in alarms(tr, telemetry=active) if x.key == "envelope"]
    assert "reason 3" in a.text and "+0.20 m/s" in a.text


def test_operator_alarms_and_duplicates():
    """An unplugged joystick is reported once even when the supervisor also stops for it."""
    sup = Supervisor(Mode.FULL, VehicleParams())
    d = sup.step(0.1, Intent(0.0, 0.0, deadman=False, input_ok=False), FLAT, Measured())
    got = alarms(StatusTracker(0.1), decision=d, operator_alarms=("joystick_lost", "estop"))
    assert sorted(keys(got)) == ["estop", "joystick_lost"]


def test_alarm_changes_by_key():
    """Raised and cleared alarms are found by key, for logging each once."""
    a, b, c = (Alarm(k, "warning", k) for k in "abc")
    raised, cleared = alarm_changes([a, b], [b, c])
    assert keys(raised) == ["c"] and keys(cleared) == ["a"]
