"""The ``[daemon]`` section of the MAS config: how ``mas run`` schedules, checks and records.

Pure (no I/O imports): mas.config imports it.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class DaemonConfig:
    record: str = field(
        default="",
        metadata={
            "help": "MCAP telemetry recording path ('' = none); strftime codes allowed, "
            "e.g. /var/lib/turnover-guard/mas-%Y%m%d-%H%M%S.mcap"
        },
    )
    spin_s: float = field(
        default=0.002,
        metadata={
            "ge": 0,
            "le": 0.02,
            "help": "sleep until this long before each cycle deadline, then yield until it "
            "(asyncio timers wake 0.2-1.5 ms late)",
        },
    )
    gil_switch_interval_s: float = field(
        default=0.0005,
        metadata={
            "gt": 0,
            "le": 0.1,
            "help": "Python's thread switch interval: how long the camera thread may hold the "
            "interpreter before the control loop gets it back (Python's default is 5 ms)",
        },
    )
    deadline_miss_fraction: float = field(
        default=0.5,
        metadata={
            "gt": 0,
            "le": 10,
            "help": "a cycle starting later than this fraction of T_s counts as a deadline miss",
        },
    )
    budget_window_cycles: int = field(
        default=10,
        metadata={
            "ge": 1,
            "le": 1000,
            "help": "cycles over which eq 1 (T_s > T_a + 2 T_d) is judged",
        },
    )
    budget_alarm_cycles: int = field(
        default=3,
        metadata={
            "ge": 1,
            "le": 1000,
            "help": "this many broken cycles within the window: TIMING_BUDGET alarm",
        },
    )
    status_interval_s: float = field(
        default=1.0,
        metadata={"gt": 0, "le": 60, "help": "systemd STATUS= line at least this often"},
    )
    heartbeat_s: float = field(
        default=0.02,
        metadata={"gt": 0, "le": 1, "help": "event-loop heartbeat period (loop-stall detection)"},
    )
    motor_stale_s: float = field(
        default=0.1,
        metadata={
            "gt": 0,
            "le": 10,
            "help": "no speed readback from the motor controller this long: MOTOR_STALE",
        },
    )
    shutdown_ramp_s: float = field(
        default=2.0,
        metadata={
            "ge": 0,
            "le": 4.0,
            "help": "on SIGTERM, brake at the pitch-safe rate for at most this long, then zero",
        },
    )

    def __post_init__(self) -> None:
        if self.budget_alarm_cycles > self.budget_window_cycles:
            raise ValueError(
                "budget_alarm_cycles: must not exceed budget_window_cycles; lower it or widen "
                "the window"
            )
