"""Sensor health as the terrain model is told it (the drivers decide; the model never guesses)."""

from __future__ import annotations

from enum import IntEnum


class SensorHealth(IntEnum):
    OK = 0
    STALE = 1  # no fresh data within the driver's timeout
    FAULT = 2  # unplugged, or the device reports a fault


def from_inclinometer_state(state: str) -> SensorHealth:
    """Map the inclinometer driver's state (ok / stale / unplugged) to a health flag."""
    return {"ok": SensorHealth.OK, "stale": SensorHealth.STALE}.get(state, SensorHealth.FAULT)
