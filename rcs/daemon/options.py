"""The options every RCS daemon command shares, and turning them into a config, a key and inputs.

``--config``, ``--peer HOST:PORT``, ``--key FILE``, ``--supervisor MODE``, ``--unsafe``,
``--record FILE.mcap``, ``--log-format`` / ``--log-level``. Errors are UsageError / ConfigError:
the dispatcher prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from common.cli import UsageError, add_log_format
from common.netaddr import parse_hostport
from common.recorder import Recorder, RecorderError
from protocol.keys import load_key
from rcs.config import RcsConfig, load_rcs_config
from rcs.haptics.matcher import Matcher
from rcs.input.evdev_device import JoystickSession
from rcs.input.joystick import Joystick
from rcs.input.keyboard import Keyboard
from rcs.supervisor import MODES

UNSAFE_REASON = (
    "--supervisor none sends the operator's command unchecked: the robot can turn over. "
    "The RCS cannot tell a real robot from a simulator, so it needs --unsafe "
    "(rcs demo, which starts its own simulator, allows it)"
)


def add_common_arguments(parser: argparse.ArgumentParser, *, peer: bool = True) -> None:
    parser.add_argument("--config", help="RCS config TOML (default: built-in defaults)")
    if peer:
        parser.add_argument("--peer", help="the MAS's HOST:PORT (overrides [link] peer)")
        parser.add_argument("--key", help="link key file, mode 0600 (overrides [link] key_file)")
    parser.add_argument(
        "--supervisor", choices=MODES, help="supervisor mode (overrides [supervisor] mode)"
    )
    parser.add_argument(
        "--unsafe",
        action="store_true",
        help="allow --supervisor none against a real robot (no turnover protection)",
    )
    parser.add_argument("--record", metavar="FILE.mcap", help="record every cycle (MCAP)")
    add_log_format(parser)


def load_config(args: argparse.Namespace) -> RcsConfig:
    """The config file (or defaults) with the command line's overrides applied."""
    cfg = load_rcs_config(args.config)
    if getattr(args, "supervisor", None):
        cfg = dataclasses.replace(
            cfg, supervisor=dataclasses.replace(cfg.supervisor, mode=args.supervisor)
        )
    return cfg


def peer_address(args: argparse.Namespace, cfg: RcsConfig) -> tuple[str, int]:
    text = getattr(args, "peer", None) or cfg.link.peer
    try:
        host, port = parse_hostport(text, what="--peer" if args.peer else "[link] peer")
    except ValueError as e:
        raise UsageError(str(e)) from None
    if port == 0:
        raise UsageError(f"peer {text}: port 0 is not a MAS address; give the MAS's port")
    return host, port


def link_key(args: argparse.Namespace, cfg: RcsConfig) -> bytes:
    """The pre-shared key (KeyFileError, a UsageError, says what is wrong and the fix)."""
    return load_key(getattr(args, "key", None) or cfg.link.key_file)


def check_unsafe(mode: str, unsafe: bool) -> None:
    """``none`` against a robot needs ``--unsafe``."""
    if mode == "none" and not unsafe:
        raise UsageError(f"{UNSAFE_REASON}; add --unsafe or choose another --supervisor")


def open_recorder(path: str | Path | None, metadata: dict[str, str]) -> Recorder | None:
    if path is None:
        return None
    try:
        return Recorder(path, metadata=metadata)
    except RecorderError as e:
        raise UsageError(str(e)) from None


def keyboard_for(cfg: RcsConfig) -> Keyboard:
    p = cfg.vehicle
    return Keyboard(Matcher.for_vehicle(p.v_max_mps, p.v_rev_max_mps, p.omega_max_rad_s))


def joystick_session(cfg: RcsConfig) -> JoystickSession:
    """A connected joystick session; UsageError (saying why) when there is no usable joystick."""
    p = cfg.vehicle
    joystick = Joystick(cfg.joystick, p.v_max_mps, p.v_rev_max_mps, p.omega_max_rad_s)
    session = JoystickSession(joystick, cfg.joystick, cfg.haptics)
    session.connect()
    return session
