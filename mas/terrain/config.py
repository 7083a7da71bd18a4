"""The ``[terrain]`` section of the MAS config."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class TerrainConfig:
    mode: Literal["paper", "full"] = field(
        default="full",
        metadata={"help": "paper = eq 9-16 as written; full = rolling terrain model (default)"},
    )
    cell_m: float = field(
        default=0.02, metadata={"ge": 0.005, "le": 0.1, "help": "height-grid cell size"}
    )
    window_m: float = field(
        default=5.0,
        metadata={
            "ge": 2.0,
            "le": 20.0,
            "help": "side of the square grid that follows the vehicle",
        },
    )
    path_step_m: float = field(
        default=0.05,
        metadata={"ge": 0.01, "le": 0.2, "help": "spacing of predicted poses ahead"},
    )
    behind_step_m: float = field(
        default=0.2,
        metadata={"ge": 0.01, "le": 0.3, "help": "spacing of predicted poses behind (reverse)"},
    )
    track_step_m: float = field(
        default=0.07,
        metadata={
            "ge": 0.005,
            "le": 0.2,
            "help": "resting-pose samples along each track (each the highest cell within "
            "half a step)",
        },
    )
    max_ahead_m: float = field(
        default=1.35,
        metadata={
            "gt": 0,
            "le": 10,
            "help": "longest corridor evaluated ahead (the window must hold it and the tracks)",
        },
    )
    max_behind_m: float = field(
        default=1.0, metadata={"ge": 0, "le": 5, "help": "longest corridor evaluated behind"}
    )
    bridge_max_m: float = field(
        default=0.25,
        metadata={
            "ge": 0,
            "le": 0.5,
            "help": "longest gap between consecutive lines that is interpolated (v_max*T_s is "
            "0.086, but over a convex crest the line runs ahead faster; the tracks span a hole "
            "this short)",
        },
    )
    bridge_max_dz_m: float = field(
        default=0.04,
        metadata={"ge": 0, "le": 0.5, "help": "larger height jumps are not bridged (occlusion)"},
    )
    min_line_points: int = field(
        default=8, metadata={"ge": 1, "le": 10000, "help": "fewer valid points = no line"}
    )
    line_dropout_s: float = field(
        default=0.25,
        metadata={
            "ge": 0,
            "le": 5,
            "help": "a missing line shorter than this keeps status OK (memory still shrinks)",
        },
    )
    blind_zone_fill: Literal["startup", "standing", "off"] = field(
        default="standing",
        metadata={
            "help": "fill never-sensed cells between the tracks and the line with the current "
            "attitude (FILLED): at start-up only, whenever standing, or never"
        },
    )
    standing_speed_mps: float = field(
        default=0.02, metadata={"ge": 0, "le": 0.5, "help": "|v| below this counts as standing"}
    )
    creep: bool = field(
        default=True,
        metadata={
            "help": "at a sensing frontier, assume the current contact plane under the front of "
            "the tracks while the CG stays over sensed ground, with status UNKNOWN (crawl)"
        },
    )
    creep_trigger_m: float = field(
        default=0.15,
        metadata={
            "ge": 0,
            "le": 2,
            "help": "creep when the sensed corridor ahead is shorter than this",
        },
    )
    creep_speed_mps: float = field(
        default=0.2,
        metadata={"ge": 0, "le": 2, "help": "creep only at or below this speed"},
    )
    creep_cg_margin_m: float = field(
        default=0.0,
        metadata={
            "ge": 0,
            "le": 2,
            "help": "the creep stops the CG this far short of the end of the sensed ground "
            "(the supervisor's unknown_margin_m comes on top)",
        },
    )

    def __post_init__(self) -> None:
        if self.window_m < 2 * (self.max_behind_m + 0.5):
            raise ValueError(
                "window_m: must cover max_behind_m behind the vehicle plus the track; enlarge it"
            )
