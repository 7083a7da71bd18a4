"""Shared plumbing for both daemons: configuration loading, logging, CLI dispatch, files."""
