"""The calibration poses and device readings, from mas.calibrate.synthetic, and the true mount
the level tests recover."""

from mas.calibrate.synthetic import calibration_poses, device_reading, euler, floor_pose
from mas.inclinometer.mount import MountConfig

TRUE_MOUNT = MountConfig(
    roll_deg=1.5, pitch_deg=-2.0, yaw_deg=180.0, roll_offset_deg=0.4, pitch_offset_deg=-0.3
)

__all__ = ["TRUE_MOUNT", "calibration_poses", "device_reading", "euler", "floor_pose"]
