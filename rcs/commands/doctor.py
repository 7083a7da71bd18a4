"""``rcs doctor [--config F] [--json]``: is this operator station ready to drive the robot?

Checks, each with a timeout and, when it fails, the concrete fix:

- ``config``: the file loads (without --config: ~/.config/turnover-guard/rcs.toml);
- ``joystick``: found (joystick.device, or by joystick.name), with the configured axes;
- ``joystick_access``: open read-write (python-evdev silently falls back to read-only, which
  loses force feedback);
- ``force_feedback``: its FF effect types and slots, and the force backend the RCS will use
  (rcs.haptics.backends.choose_backend);
- ``key_file``: the link key is present, mode 0600, 32 bytes;
- ``peer``: the MAS answers a real handshake over UDP with this key, and the round trip. The
  handshake is deliberately left unfinished (no confirmation, no commands), so a session the
  robot has with another station is not disturbed; the MAS forgets the half-open one within
  5 s.

Exit status 0 when everything passes, 1 otherwise (2 for bad arguments).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from common import doctor
from common.cli import UsageError
from common.config import ConfigError
from common.doctor import Check, CheckResult, failed, in_thread, passed
from common.logs import configure
from common.netaddr import parse_hostport
from rcs.config import RcsConfig, load_rcs_config

DEFAULT_CONFIG = "~/.config/turnover-guard/rcs.toml"
HANDSHAKE_ATTEMPTS = 3
HANDSHAKE_WAIT_S = 0.5  # per attempt
FF_NAMES = {
    0x50: "rumble",
    0x51: "periodic",
    0x52: "constant",
    0x53: "spring",
    0x54: "friction",
    0x55: "damper",
    0x56: "inertia",
    0x57: "ramp",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    doctor.add_arguments(parser, DEFAULT_CONFIG)


def load(path: str | None) -> tuple[RcsConfig | None, CheckResult]:
    if path is None:
        default = Path(DEFAULT_CONFIG).expanduser()
        if not default.exists():
            return RcsConfig(), failed(
                "config",
                f"no {default}: checking the built-in defaults",
                f"mkdir -p {default.parent} && cp deploy/rcs.example.toml {default}, then set "
                "[link] peer and [joystick] (or pass --config)",
            )
        path = str(default)
    try:
        cfg = load_rcs_config(path)
    except ConfigError as e:
        return None, failed("config", str(e).split(". Fix: ")[0], e.fix)
    return cfg, passed("config", f"{path} loads")


Opener = Callable[[str], Any]
Finder = Callable[[str], str]


def _default_opener(path: str) -> Any:
    from rcs.input.evdev_device import open_device

    return open_device(path)


def _default_finder(name: str) -> str:
    from rcs.input.evdev_device import find_device

    return find_device(name)


def joystick_checks(cfg: RcsConfig, opener: Opener, finder: Finder) -> list[CheckResult]:
    """Find and open the joystick, look at its axes, access and force feedback (blocking)."""
    from rcs.haptics.backends import HapticsError, choose_backend, ff_capabilities
    from rcs.input.codes import EV_ABS
    from rcs.input.evdev_device import REMEDY, is_writable, read_only_reason

    j, h = cfg.joystick, cfg.haptics
    try:
        path = j.device or finder(j.name)
        dev = opener(path)
    except UsageError as e:
        text = str(e)
        fix = (
            REMEDY
            if "permission denied" in text
            else (
                "plug the joystick in; find it with `ls -l /dev/input/by-id/` and set "
                "[joystick] device (or [joystick] name)"
            )
        )
        return [failed("joystick", text, fix)]
    try:
        out = []
        caps = dev.capabilities(verbose=False, absinfo=False)
        axes = {int(c[0]) if isinstance(c, tuple) else int(c) for c in caps.get(EV_ABS, [])}
        wanted = ((j.v_axis, j.v_code), (j.omega_axis, j.omega_code))
        missing = [a for a, c in wanted if c not in axes]
        if missing:
            out.append(
                failed(
                    "joystick",
                    f"{dev.name} ({path}) has no {', '.join(missing)}",
                    "set [joystick] v_axis / omega_axis to axes it has (`evtest` lists them)",
                )
            )
        else:
            out.append(
                passed("joystick", f"{dev.name} ({path}), axes {j.v_axis} and {j.omega_axis}")
            )
        writable = is_writable(dev)
        if writable:
            out.append(passed("joystick_access", f"{path} open read-write"))
        else:
            out.append(failed("joystick_access", read_only_reason(str(path)), REMEDY))
        ff = ff_capabilities(dev)
        names = ", ".join(sorted(FF_NAMES.get(c, hex(c)) for c in ff)) or "none"
        slots = getattr(dev, "ff_effects_count", 0)
        try:
            backend = choose_backend(dev, h, writable=writable).kind
        except HapticsError as e:
            out.append(failed("force_feedback", str(e), 'set [haptics] backend = "auto"'))
            return out
        detail = f"effects: {names}; {slots} slots; backend: {backend}"
        if backend == "none" and h.enabled and h.backend != "none":
            fix = (
                REMEDY
                if not writable
                else "this joystick has no spring, constant or rumble effect: use a "
                "force-feedback joystick, or set [haptics] enabled = false to rely on the "
                "console's visual cue"
            )
            out.append(failed("force_feedback", detail + " (no force: visual cue only)", fix))
        else:
            out.append(passed("force_feedback", detail))
        return out
    finally:
        with contextlib.suppress(Exception):
            dev.close()


class _Probe(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.queue: asyncio.Queue[tuple[bytes, Any, float] | None] = asyncio.Queue()
        self.refused = False

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.queue.put_nowait((data, addr, asyncio.get_running_loop().time()))

    def error_received(self, exc: Exception) -> None:
        if isinstance(exc, ConnectionRefusedError):
            self.refused = True
            self.queue.put_nowait(None)


async def check_peer(cfg: RcsConfig, psk: bytes) -> CheckResult:
    """A ClientHello to the MAS; its ServerHello must verify with our key. Not confirmed."""
    from protocol.config import LinkConfig
    from protocol.link import Link

    try:
        peer = parse_hostport(cfg.link.peer, what="[link] peer")
    except ValueError as e:
        return failed("peer", str(e).split(";")[0], "set [link] peer to the MAS's HOST:PORT")
    loop = asyncio.get_running_loop()
    try:
        transport, probe = await loop.create_datagram_endpoint(_Probe, remote_addr=peer)
    except OSError as e:
        return failed(
            "peer",
            f"cannot reach {peer[0]}:{peer[1]}: {e.strerror or e}",
            "check [link] peer (the MAS's address) and this machine's network",
        )
    link_cfg = LinkConfig.for_cycle(cfg.link.cycle_period_s, cfg.link.lost_after_cycles)
    try:
        for _ in range(HANDSHAKE_ATTEMPTS):
            link = Link.client(psk, peer, link_cfg)
            link.connect(loop.time())
            sent_at = loop.time()
            for data, _addr in link.datagrams_to_send(sent_at):
                transport.sendto(data)
            deadline = sent_at + HANDSHAKE_WAIT_S
            while (left := deadline - loop.time()) > 0:
                try:
                    item = await asyncio.wait_for(probe.queue.get(), left)
                except TimeoutError:
                    break
                if item is None:
                    break
                data, addr, at = item
                link.receive_datagram(data, addr, at)
                stats = link.stats()
                if stats.accepted:
                    rtt_ms = (at - sent_at) * 1e3
                    link.close()  # the confirmation is never sent: no session is taken over
                    return passed(
                        "peer",
                        f"the MAS at {peer[0]}:{peer[1]} answered the handshake in "
                        f"{rtt_ms:.1f} ms with the same key (left unfinished: no session "
                        "is taken over)",
                    )
                if stats.rejected:
                    return failed(
                        "peer",
                        f"{peer[0]}:{peer[1]} answered, but not with this key "
                        f"({', '.join(stats.rejected)})",
                        "copy the same link key to both machines (rcs keygen on one, scp to "
                        "the other, chmod 600)",
                    )
            if probe.refused:
                return failed(
                    "peer",
                    f"{peer[0]}:{peer[1]} refused: nothing listens on that port",
                    "start the MAS (`sudo systemctl start mas`; `journalctl -u mas`) or fix "
                    "[link] peer / the MAS's [link] listen",
                )
        return failed(
            "peer",
            f"no answer from {peer[0]}:{peer[1]} to {HANDSHAKE_ATTEMPTS} handshakes in "
            f"{HANDSHAKE_ATTEMPTS * HANDSHAKE_WAIT_S:g} s",
            "is the MAS running and reachable (`ping`, a firewall on UDP)? A MAS with a "
            "different key ignores the hello: copy the same key to both machines",
        )
    finally:
        transport.close()


def checks(
    cfg: RcsConfig, opener: Opener = _default_opener, finder: Finder = _default_finder
) -> list[Check]:
    async def joystick() -> list[CheckResult]:
        return await in_thread(lambda: joystick_checks(cfg, opener, finder), 4.0)

    async def key_file() -> CheckResult:
        return doctor.check_key_file(cfg.link.key_file)

    async def peer() -> CheckResult:
        from protocol.keys import KeyFileError, load_key

        try:
            psk = load_key(cfg.link.key_file)
        except KeyFileError:
            return failed("peer", "not tried: no usable key file", "fix key_file first")
        return await check_peer(cfg, psk)

    return [
        Check("joystick", joystick, 5.0, "the input device did not answer: replug the joystick"),
        Check("key_file", key_file, 2.0),
        Check("peer", peer, HANDSHAKE_ATTEMPTS * HANDSHAKE_WAIT_S + 2.0),
    ]


def run(args: argparse.Namespace) -> int:
    configure("console", args.log_level)
    cfg, config_result = load(args.config)
    results = [config_result]
    if cfg is not None:
        results += asyncio.run(doctor.run_checks(checks(cfg)))
    return doctor.report(results, args, "rcs doctor")
