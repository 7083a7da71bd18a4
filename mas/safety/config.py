"""The ``[envelope]`` section of the MAS config: the robot-side safety envelope (issue 9).

The envelope runs the RCS ``full`` supervisor's own bounds (``vehicle.limits.envelope``) on the
MAS's fresher terrain prediction, so its options are :class:`~vehicle.limits.LimitOptions` with
slightly looser defaults: a correct RCS in ``full`` mode must never be clamped, while an RCS
running ``none`` (or a faulty one) still is. There is no "enabled" key: the envelope is switched
off only by ``mas run --unsafe`` (``MasCore(..., envelope=False)``), never by a config file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vehicle.limits import LimitOptions


@dataclass(frozen=True)
class CutoffConfig:
    """``[envelope.cutoff]``: the last-resort check on the measured attitude and its rates.

    It trips (motors stopped, latched as a local fault) when the attitude the inclinometer
    measures is already past a static limit, or when a roll or pitch rate carries it past one
    within ``lookahead_s`` (tip onset). The defaults never trip on the shipped benign scenarios
    or on the paper's Path 1 (docs/envelope.md has the measured peaks).
    """

    past_limit_g: float = field(
        default=0.0,
        metadata={
            "ge": 0,
            "le": 1,
            "help": "trip when the measured attitude is past a static limit by more than this, in g",
        },
    )
    rate_tau_s: float = field(
        default=0.15,
        metadata={
            "ge": 0,
            "le": 5,
            "help": "low-pass time constant on the differentiated inclinometer (0 = none)",
        },
    )
    roll_rate_dps: float = field(
        default=20.0,
        metadata={
            "gt": 0,
            "le": 1000,
            "help": "a roll rate towards a limit at least this fast can be tip onset",
        },
    )
    pitch_rate_dps: float = field(
        default=20.0,
        metadata={
            "gt": 0,
            "le": 1000,
            "help": "a pitch rate towards a limit at least this fast can be tip onset",
        },
    )
    lookahead_s: float = field(
        default=0.3,
        metadata={
            "ge": 0,
            "le": 5,
            "help": "tip onset: the attitude extrapolated this far at the measured rate is past "
            "a static limit",
        },
    )
    onset_margin_g: float = field(
        default=0.05,
        metadata={
            "ge": 0,
            "le": 1,
            "help": "a rate trip needs the static margin already inside the supervisor's safety "
            "margin: a vehicle pivoting onto a ramp edge pitches fast too, but far from its limits",
        },
    )
    max_gap_s: float = field(
        default=0.5,
        metadata={
            "gt": 0,
            "le": 10,
            "help": "inclinometer readings further apart than this restart the rate estimate",
        },
    )


@dataclass(frozen=True)
class EnvelopeConfig:
    """The envelope's bounds (a subset of LimitOptions, with looser defaults) and its own settings.

    Looser than the RCS supervisor's defaults (0.05 g, 0.10 m, 0.10 m): the RCS's ``full`` mode
    keeps inside these by construction, so the envelope binds only on a command that does not.
    """

    margin_g: float = field(
        default=0.02,
        metadata={"ge": 0, "le": 1, "help": "safety margin on every bound, in units of g"},
    )
    latency_s: float = field(
        default=0.2,
        metadata={
            "gt": 0,
            "le": 2,
            "help": "from crossing a bound to braking at the motors: grace_s plus the motors' "
            "own response (about 0.05 s)",
        },
    )
    stop_margin_m: float = field(
        default=0.05,
        metadata={"ge": 0, "le": 5, "help": "stop this far before a no-go sample"},
    )
    unknown_margin_m: float = field(
        default=0.05,
        metadata={"ge": 0, "le": 5, "help": "stop this far before unsensed terrain"},
    )
    crawl_mps: float = field(
        default=0.15,
        metadata={"ge": 0, "le": 2, "help": "speed cap while the terrain is unknown or stale"},
    )
    reverse_cap_mps: float = field(
        default=0.15,
        metadata={
            "ge": 0,
            "le": 2,
            "help": "reverse speed cap where the terrain behind is unknown",
        },
    )
    stale_after_s: float = field(
        default=0.35,
        metadata={"gt": 0, "le": 10, "help": "a prediction older than this is stale: crawl"},
    )
    min_brake_mps2: float = field(
        default=0.2,
        metadata={
            "gt": 0,
            "le": 20,
            "help": "braking always allowed, even where pitch forbids a_c",
        },
    )
    grace_s: float = field(
        default=0.15,
        metadata={
            "ge": 0,
            "le": 1,
            "help": "a command may lag the envelope's own braking (or allowed ramp) by this long "
            "before it is clamped: the RCS ramps in steps of T_s/2 and the link delays them",
        },
    )
    omega_tolerance_dps: float = field(
        default=0.0,
        metadata={
            "ge": 0,
            "le": 90,
            "help": "the omega bounds are widened by this much (attitude-filter differences)",
        },
    )
    cutoff: CutoffConfig = field(default_factory=CutoffConfig)

    def __post_init__(self) -> None:
        if self.grace_s >= self.latency_s:
            raise ValueError(
                "grace_s: must be shorter than latency_s (the stop distance covers the grace); "
                "lower grace_s or raise latency_s"
            )

    def limit_options(self) -> LimitOptions:
        """The shared envelope's options (vehicle.limits) for these settings."""
        return LimitOptions(
            margin_g=self.margin_g,
            latency_s=self.latency_s,
            crawl_mps=self.crawl_mps,
            reverse_cap_mps=self.reverse_cap_mps,
            stop_margin_m=self.stop_margin_m,
            unknown_margin_m=self.unknown_margin_m,
            stale_after_s=self.stale_after_s,
            min_brake_mps2=self.min_brake_mps2,
        )
