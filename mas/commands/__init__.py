"""``mas`` subcommands, one module each (see common.cli)."""
