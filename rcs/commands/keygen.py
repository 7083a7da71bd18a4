"""``rcs keygen FILE [--force]``: write a fresh pre-shared link key, mode 0600."""

from __future__ import annotations

import argparse

from protocol.keys import generate_key_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="where to write the key (64 hex digits; mode 0600)")
    parser.add_argument(
        "--force", action="store_true", help="replace an existing key file (atomically)"
    )


def run(args: argparse.Namespace) -> int:
    path = generate_key_file(args.file, force=args.force)
    print(
        f"wrote a new 32-byte link key to {path} (mode 0600). Install the same file on the robot "
        "and the operator station as [link] key_file, over a secure channel (e.g. scp), mode 0600."
    )
    return 0
