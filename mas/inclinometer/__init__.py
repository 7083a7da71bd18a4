"""The inclinometer: MicroStrain protocol parsers (sans-IO), the mount transform into {B}, and
(in :mod:`mas.inclinometer.driver`) the asyncio serial driver. The acceleration-error model and
its compensation are shared with the simulator and the RCS: ``vehicle.inclinometer``.

Everything here except ``driver`` is pure and imports no I/O library.
"""

from mas.inclinometer.attitude import DeviceAttitude, ParserStats
from mas.inclinometer.config import InclinometerConfig
from mas.inclinometer.gx1 import Gx1Parser
from mas.inclinometer.mip import MipParser
from mas.inclinometer.mount import Mount, MountConfig

__all__ = [
    "DeviceAttitude",
    "Gx1Parser",
    "InclinometerConfig",
    "MipParser",
    "Mount",
    "MountConfig",
    "ParserStats",
    "make_parser",
]


def make_parser(protocol: str) -> Gx1Parser | MipParser:
    """The parser for ``[inclinometer] protocol``."""
    if protocol == "gx1":
        return Gx1Parser()
    if protocol == "mip":
        return MipParser()
    raise ValueError(f"protocol: unknown inclinometer protocol {protocol!r}; use gx1 or mip")
