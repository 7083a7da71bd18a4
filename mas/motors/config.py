"""The ``[motors]`` section of the MAS config: which backend drives the tracks, and how."""

from __future__ import annotations

from dataclasses import dataclass, field

from mas.motors.kinematics import DriveGeometry

# The controller's own serial watchdog must outlast the MAS command watchdog by this much, so
# the MAS's controlled (pitch-safe) stop always acts first and the controller's is the backstop.
WATCHDOG_HEADROOM_MS = 100


@dataclass(frozen=True)
class MotorsConfig:
    backend: str = field(
        default="roboteq",
        metadata={"choices": ("roboteq", "sim"), "help": "motor driver backend"},
    )
    port: str = field(
        default="/dev/roboteq",
        metadata={"help": "serial device of the controller (deploy/99-turnover-guard.rules)"},
    )
    baud: int = field(default=115200, metadata={"gt": 0, "help": "serial bit rate, 8N1"})
    left_channel: int = field(
        default=1, metadata={"ge": 1, "le": 2, "help": "controller channel of the left track"}
    )
    right_channel: int = field(
        default=2, metadata={"ge": 1, "le": 2, "help": "controller channel of the right track"}
    )
    left_direction: int = field(
        default=1,
        metadata={"help": "1 if a positive motor RPM drives the left track forward, else -1"},
    )
    right_direction: int = field(
        default=1,
        metadata={"help": "1 if a positive motor RPM drives the right track forward, else -1"},
    )
    sprocket_radius_m: float = field(
        default=0.08, metadata={"gt": 0, "le": 2, "help": "effective radius of the drive sprocket"}
    )
    gear_ratio: float = field(
        default=20.0,
        metadata={"gt": 0, "le": 10000, "help": "motor revolutions per sprocket revolution"},
    )
    max_rpm: float = field(
        default=3000.0,
        metadata={"gt": 0, "le": 65535, "help": "motor RPM limit (the controller's MXRPM)"},
    )
    command_mode: str = field(
        default="speed",
        metadata={
            "choices": ("speed", "open_loop"),
            "help": "speed: !S in RPM (closed loop, needs encoders); open_loop: !G -1000..1000",
        },
    )
    controller_watchdog_ms: int = field(
        default=350,
        metadata={
            "ge": 1,
            "le": 65000,
            "help": "^RWD: the controller stops the motors after this long without a command",
        },
    )
    decel_mps2: float = field(
        default=1.5,
        metadata={
            "gt": 0,
            "le": 20,
            "help": "^MDEC as a track deceleration: at least the supervisor's a_c, no more than pitch-safe",
        },
    )
    accel_mps2: float = field(
        default=3.0,
        metadata={
            "gt": 0,
            "le": 50,
            "help": "^MAC as a track acceleration; above a_c so the MAS shapes the ramp",
        },
    )
    disable_echo: bool = field(
        default=True,
        metadata={"help": "send ^ECHOF 1 on connect (the driver copes with echo either way)"},
    )
    reply_timeout_ms: int = field(
        default=50,
        metadata={"ge": 5, "le": 5000, "help": "how long to wait for + / - or an answer"},
    )
    max_consecutive_errors: int = field(
        default=3,
        metadata={
            "ge": 1,
            "le": 100,
            "help": "failed exchanges in a row before the driver latches a fault",
        },
    )

    def __post_init__(self) -> None:
        for name in ("left_direction", "right_direction"):
            if getattr(self, name) not in (1, -1):
                raise ValueError(
                    f"{name}: expected 1 or -1, got {getattr(self, name)!r}; set it to 1 or -1"
                )
        if self.left_channel == self.right_channel:
            raise ValueError(
                f"right_channel: both tracks are on channel {self.left_channel}; "
                "give the left and right track different channels (1 and 2)"
            )

    def geometry(self, track_width_m: float) -> DriveGeometry:
        return DriveGeometry(
            track_width_m=track_width_m,
            sprocket_radius_m=self.sprocket_radius_m,
            gear_ratio=self.gear_ratio,
            max_rpm=self.max_rpm,
            left_direction=self.left_direction,
            right_direction=self.right_direction,
        )

    def check_watchdog(self, host_watchdog_s: float) -> None:
        """Raise ValueError unless ^RWD outlasts the MAS watchdog by WATCHDOG_HEADROOM_MS."""
        need = round(host_watchdog_s * 1000) + WATCHDOG_HEADROOM_MS
        if self.controller_watchdog_ms < need:
            raise ValueError(
                f"controller_watchdog_ms: {self.controller_watchdog_ms} ms is shorter than the MAS "
                f"command watchdog ({host_watchdog_s * 1000:.0f} ms) + {WATCHDOG_HEADROOM_MS} ms; "
                f"set it to at least {need}"
            )
