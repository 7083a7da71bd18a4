"""End-to-end fixtures: real processes over 127.0.0.1 (see procs.py)."""

from tests.e2e.procs import key, procs

__all__ = ["key", "procs"]
