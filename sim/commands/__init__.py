"""Subcommands of ``python -m sim`` (each: add_arguments(parser), run(args) -> int)."""
