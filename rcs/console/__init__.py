"""The operator console: a rich Live terminal UI over one RCS run, with keyboard driving."""
