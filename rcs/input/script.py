"""A scenario's operator script: piecewise-constant intended commands (DESIGN.md §6 ``[[operator]]``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class OperatorStep:
    """From ``t_s`` on, the operator asks for (v_mps, omega_dps) with the deadman as given."""

    t_s: float
    v_mps: float
    omega_dps: float  # positive = left turn
    deadman: bool = True
