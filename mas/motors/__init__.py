"""Track motors: the RoboteQ codec, drive kinematics, and driver backends chosen by name.

Backends are registered as ``name -> "module:Class"`` and imported only when created
(python-can's interface registry is the model), so the ``sim`` backend never imports pyserial.
Each backend class provides ``from_config(config, **kwargs)``.

    driver = create_driver(cfg.motors, track_width_m=cfg.vehicle.track_width_m,
                           host_watchdog_s=0.25)
    await driver.open()                      # MotorError: one line naming device and fix
    await driver.set_speeds(left_rpm, right_rpm)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from mas.motors.config import MotorsConfig

if TYPE_CHECKING:
    from mas.motors.base import MotorDriver

BACKENDS: dict[str, str] = {
    "roboteq": "mas.motors.roboteq:RoboteqDriver",
    "sim": "mas.motors.sim:SimMotorDriver",
}


def create_driver(config: MotorsConfig, **kwargs: Any) -> MotorDriver:
    """Build the backend named by ``config.backend``.

    Keyword arguments are passed to its ``from_config``: ``track_width_m`` (both),
    ``host_watchdog_s`` (roboteq: checks ^RWD against the MAS watchdog), ``sink`` and
    ``readback`` (sim), ``clock`` (both).
    """
    try:
        target = BACKENDS[config.backend]
    except KeyError:
        raise ValueError(
            f"backend: unknown motor backend {config.backend!r}; use one of {', '.join(BACKENDS)}"
        ) from None
    module_name, _, class_name = target.partition(":")
    cls = getattr(importlib.import_module(module_name), class_name)
    driver: MotorDriver = cls.from_config(config, **kwargs)
    return driver


__all__ = ["BACKENDS", "MotorsConfig", "create_driver"]
