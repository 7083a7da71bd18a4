"""`rcs doctor`: the joystick checks on a fake evdev device (found, read-write, FF backend),
the peer check as a real (unfinished) handshake with a MAS link over UDP, and the CLI here."""

import asyncio
import json
import socket
from pathlib import Path

import pytest

from common.cli import UsageError
from protocol.udp import LinkEndpoint, open_server
from rcs.cli import main
from rcs.commands.doctor import check_peer, joystick_checks
from rcs.config import RcsConfig, RcsLinkConfig
from rcs.haptics.config import HapticsConfig
from tests.calibration.emulator_thread import EmulatorThread
from tests.input.fake_evdev import FF_RUMBLE, FF_SPRING, FakeDevice

KEY = bytes(range(32))


def run_joystick(
    dev: FakeDevice | None, cfg: RcsConfig | None = None
) -> dict[str, dict[str, object]]:
    cfg = cfg or RcsConfig()

    def opener(path: str) -> FakeDevice:
        if dev is None:
            raise UsageError(f"no such input device {path}; check joystick.device")
        return dev

    results = joystick_checks(cfg, opener, lambda name: "/dev/input/event-fake")
    return {r.name: {"ok": r.ok, "detail": r.detail, "fix": r.fix} for r in results}


def test_force_feedback_joystick_passes_with_the_spring_backend():
    """A read-write FF joystick: found with its axes, read-write, backend 'spring'."""
    dev = FakeDevice()
    out = run_joystick(dev)
    assert all(c["ok"] for c in out.values()), out
    assert "ABS_Y and ABS_X" in str(out["joystick"]["detail"])
    assert "backend: spring" in str(out["force_feedback"]["detail"]) and "16 slots" in str(
        out["force_feedback"]["detail"]
    )
    assert dev.closed and dev.uploads == []  # looked at, nothing uploaded


def test_read_only_joystick_names_the_group_fix():
    """Opened read-only (no input group): access fails and force feedback is lost, both with the fix."""
    out = run_joystick(FakeDevice(writable=False))
    assert not out["joystick_access"]["ok"] and "input" in str(out["joystick_access"]["fix"])
    assert not out["force_feedback"]["ok"] and "backend: none" in str(
        out["force_feedback"]["detail"]
    )


def test_rumble_only_and_no_ff():
    """Rumble only: the rumble cue backend; no FF at all: a failed check saying how to accept it."""
    out = run_joystick(FakeDevice(ff=(FF_RUMBLE,)))
    assert out["force_feedback"]["ok"] and "backend: rumble" in str(out["force_feedback"]["detail"])
    out = run_joystick(FakeDevice(ff=()))
    assert not out["force_feedback"]["ok"] and "enabled = false" in str(
        out["force_feedback"]["fix"]
    )
    cfg = RcsConfig(haptics=HapticsConfig(backend="spring"))
    out = run_joystick(FakeDevice(ff=(FF_RUMBLE,)), cfg)
    assert not out["force_feedback"]["ok"] and "auto" in str(out["force_feedback"]["fix"])
    assert FF_SPRING  # the fake's codes are the kernel's


def test_missing_joystick_and_missing_axis():
    """No device: one failed check with the by-id hint; a device without ABS_Y: the axis fix."""
    out = run_joystick(None)
    assert list(out) == ["joystick"] and "/dev/input/by-id" in str(out["joystick"]["fix"])
    from tests.input.fake_evdev import ABS_X, AbsInfo

    out = run_joystick(FakeDevice(axes={ABS_X: AbsInfo(512, 0, 1023, 0, 16, 0)}))
    assert not out["joystick"]["ok"] and "ABS_Y" in str(out["joystick"]["detail"])


@pytest.fixture
def mas_link():
    """A real MAS-side link listening on 127.0.0.1 in a background loop."""
    th = EmulatorThread()

    async def start() -> LinkEndpoint:
        return await open_server(KEY, ("127.0.0.1", 0))

    ep = th.call(start())
    yield ep
    th.loop.call_soon_threadsafe(ep.close)
    th.close()


def cfg_for(port: int) -> RcsConfig:
    return RcsConfig(link=RcsLinkConfig(peer=f"127.0.0.1:{port}"))


async def test_peer_answers_the_handshake_without_losing_its_session(mas_link):
    """Same key: the MAS answers in a measured RTT; the handshake stays unfinished."""
    port = mas_link.local_address[1]
    r = await check_peer(cfg_for(port), KEY)
    assert r.ok and "answered the handshake in" in r.detail and " ms " in r.detail
    await asyncio.sleep(0.05)
    stats = mas_link.stats()
    assert stats.sessions == 0 and stats.state == "connecting"  # no session was taken over


async def test_wrong_key_and_nothing_listening(mas_link):
    """A MAS with another key ignores the hello; a closed port is refused. Both say what to do."""
    port = mas_link.local_address[1]
    r = await check_peer(cfg_for(port), bytes(32))
    assert not r.ok and "same key" in r.fix
    assert mas_link.stats().rejected  # the MAS dropped and counted our hellos
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]
    r = await check_peer(cfg_for(free), KEY)
    assert not r.ok and ("refused" in r.detail or "no answer" in r.detail)
    assert "MAS" in r.fix


def test_cli_on_this_machine(tmp_path: Path, capsys):
    """No joystick, no key here: clean failed checks with fixes, JSON contract, exit 1."""
    cfg = tmp_path / "rcs.toml"
    cfg.write_text(f'[link]\nkey_file = "{tmp_path}/link.key"\npeer = "127.0.0.1:9"\n')
    code = main(["doctor", "--config", str(cfg), "--json"])
    captured = capsys.readouterr()
    assert code == 1 and captured.err == ""
    checks = {c["name"]: c for c in json.loads(captured.out)["checks"]}
    assert {"config", "joystick", "key_file", "peer"} <= set(checks)
    assert checks["config"]["ok"]
    assert all(c["fix"] for c in checks.values() if not c["ok"])
