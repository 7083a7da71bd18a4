"""Reflective force (eq 30-32, Table 4): matcher and inverse, spring parameters, struct ff_effect,
and the FF backends (native spring, software spring, rumble, none)."""

from rcs.haptics.config import HapticsConfig
from rcs.haptics.matcher import AxisMatcher, Matcher
from rcs.haptics.spring import AxisSprings, SpringParams, oriented, reflect, reflect_decision

__all__ = [
    "AxisMatcher",
    "AxisSprings",
    "HapticsConfig",
    "Matcher",
    "SpringParams",
    "oriented",
    "reflect",
    "reflect_decision",
]
