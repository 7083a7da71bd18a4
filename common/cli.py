"""Subcommand dispatch for the ``mas`` and ``rcs`` executables.

Commands are registered by name as ``("package.module", "one-line summary")`` and imported only
when chosen
(python-can's backend registry is the model), so ``rcs bounds`` never imports OpenCV and a
missing optional library breaks only the command that needs it. Each command module provides::

    def add_arguments(parser: argparse.ArgumentParser) -> None
    def run(args: argparse.Namespace) -> int

User errors (:class:`UsageError`, :class:`~common.config.ConfigError`) print one line and exit 2,
with no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Mapping, Sequence
from typing import Protocol, cast

from common.config import ConfigError

EXIT_OK = 0
EXIT_FAIL = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """A bad argument, file or device a user can fix. The message says what and how."""


class CommandModule(Protocol):
    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def run(self, args: argparse.Namespace) -> int: ...


def add_log_format(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--log-format",
        choices=("auto", "console", "json"),
        default="auto",
        help="log rendering (default: console on a terminal, JSON lines otherwise)",
    )
    parser.add_argument(
        "--log-level", choices=("debug", "info", "warning", "error"), default="info"
    )


def dispatch(
    prog: str,
    description: str,
    commands: Mapping[str, tuple[str, str]],
    argv: Sequence[str] | None = None,
) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    if not args_list or args_list[0] in ("-h", "--help"):
        _print_overview(prog, description, commands)
        return EXIT_OK if args_list else EXIT_USAGE
    name, rest = args_list[0], args_list[1:]
    if name not in commands:
        print(
            f"{prog}: error: unknown command '{name}'. Commands: {', '.join(commands)}",
            file=sys.stderr,
        )
        return EXIT_USAGE
    try:
        module = cast(CommandModule, importlib.import_module(commands[name][0]))
    except ImportError as e:
        print(
            f"{prog} {name}: error: cannot load this command ({e}). Fix: reinstall with `make setup`",
            file=sys.stderr,
        )
        return EXIT_USAGE
    parser = argparse.ArgumentParser(prog=f"{prog} {name}", description=commands[name][1])
    module.add_arguments(parser)
    args = parser.parse_args(rest)  # argparse exits 2 with its own one-line message
    try:
        return module.run(args)
    except (UsageError, ConfigError) as e:
        print(f"{prog} {name}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prog} {name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_FAIL


def _print_overview(prog: str, description: str, commands: Mapping[str, tuple[str, str]]) -> None:
    print(f"usage: {prog} COMMAND [options]\n\n{description}\n\ncommands:")
    for name, (_module, summary) in commands.items():
        print(f"  {name:<14}{summary}")
    print(f"\nRun '{prog} COMMAND --help' for a command's options.")
