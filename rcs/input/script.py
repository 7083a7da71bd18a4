"""A scenario's operator script: piecewise-constant intended commands (DESIGN.md §6 ``[[operator]]``)."""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from common.config import ConfigError
from rcs.supervisor.inputs import Intent


@dataclass(frozen=True)
class OperatorStep:
    """From ``t_s`` on, the operator asks for (v_mps, omega_dps) with the deadman as given."""

    t_s: float
    v_mps: float
    omega_dps: float  # positive = left turn
    deadman: bool = True


_KEYS = {"t_s", "v_mps", "omega_dps", "deadman"}


def steps_from_toml(
    items: Sequence[Mapping[str, Any]], source: str = "<scenario>"
) -> list[OperatorStep]:
    """Validate a scenario's ``[[operator]]`` tables; errors name ``operator[i].key`` and the fix."""
    steps: list[OperatorStep] = []
    for i, item in enumerate(items):
        where = f"operator[{i}]"
        if not isinstance(item, Mapping):
            raise ConfigError(source, where, "expected a table", "write it as [[operator]]")
        unknown = sorted(set(item) - _KEYS)
        if unknown:
            raise ConfigError(
                source, f"{where}.{unknown[0]}", "unknown key", f"use {', '.join(sorted(_KEYS))}"
            )
        values: dict[str, float] = {}
        for key in ("t_s", "v_mps", "omega_dps"):
            if key not in item:
                raise ConfigError(source, f"{where}.{key}", "missing", f"add {key} = <number>")
            v = item[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(
                    source, f"{where}.{key}", f"expected a finite number, got {v!r}", "fix it"
                )
            values[key] = float(v)
        deadman = item.get("deadman", True)
        if not isinstance(deadman, bool):
            raise ConfigError(
                source, f"{where}.deadman", f"expected true or false, got {deadman!r}", "fix it"
            )
        if values["t_s"] < 0 or (steps and values["t_s"] < steps[-1].t_s):
            raise ConfigError(
                source,
                f"{where}.t_s",
                f"{values['t_s']} is negative or earlier than the step before",
                "list the steps in time order from t_s = 0",
            )
        steps.append(OperatorStep(values["t_s"], values["v_mps"], values["omega_dps"], deadman))
    return steps


class ScriptedOperator:
    """The intended command at time t: the last step with t_s <= t (nothing before the first)."""

    def __init__(self, steps: Sequence[OperatorStep]) -> None:
        self.steps = sorted(steps, key=lambda s: s.t_s)
        self._times = [s.t_s for s in self.steps]

    def intent(self, t_s: float) -> Intent:
        i = bisect.bisect_right(self._times, t_s) - 1
        if i < 0:
            return Intent(0.0, 0.0, deadman=False)
        s = self.steps[i]
        if not s.deadman:
            return Intent(0.0, 0.0, deadman=False)
        return Intent(s.v_mps, math.radians(s.omega_dps), deadman=True)
