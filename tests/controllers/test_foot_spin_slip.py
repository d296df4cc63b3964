"""FootSpin's pose estimate when the turning foot's wheels slip or stall, on a hand-made foot.

Truth: the fake foot's own yaw, integrated from how far it really turns each tick (a fraction
of what its wheels say, or nothing for a stalled wheel), and its yaw joint reporting that true
angle under the still arm (q1 = arm heading - foot yaw); the rear foot never moves.
"""

import math

import numpy as np
import pytest

from controllers.hardware import FootState, MagnetMode, Observation
from controllers.kinematics import Foot, home_arm
from controllers.robot import RobotGeometry
from controllers.steer import FootSpin, RobotPose

DT = 0.02
GEO = RobotGeometry()


def _foot(angles: np.ndarray) -> FootState:
    return FootState(
        magnet_mode=MagnetMode.UNTOUCHED,
        gap_m=0.001,
        contact_force_n=0.0,
        wheel_angle_rad=(float(angles[0]), float(angles[1])),
        wheel_speed_rad_s=(0.0, 0.0),
        imu_quat_wxyz=(1.0, 0.0, 0.0, 0.0),
        imu_gyro_rad_s=(0.0, 0.0, 0.0),
        imu_accel_m_s2=(0.0, 0.0, 9.81),
    )


class SlippingFoot:
    """A front foot turning in place under a still arm (heading `arm_rad`) that turns only
    `grip` of what its wheels roll; with `stalled` its right wheel does not turn at all."""

    def __init__(self, arm_rad: float, grip: float, stalled: bool = False):
        self.arm = arm_rad
        self.yaw = arm_rad  # the arm straight: q1 = 0
        self.grip = grip
        self.stalled = stalled
        self.enc = np.zeros(4)
        self.t = 0.0

    def obs(self) -> Observation:
        q = home_arm().copy()
        q[0] = self.arm - self.yaw
        return Observation(self.t, tuple(q), (0.0,) * 6, (_foot(self.enc[:2]), _foot(self.enc[2:])))

    def apply(self, wheels) -> None:
        left, right = wheels[0], wheels[1]
        rolled = np.array([left, 0.0 if self.stalled else right]) * DT
        # the turn the commanded wheels would make, of which the foot makes `grip`
        self.yaw += self.grip * (right - left) * GEO.wheel_radius_m / GEO.track_m * DT
        self.enc[:2] += rolled
        self.t += DT


@pytest.mark.parametrize("grip, stalled", [(0.5, False), (0.3, True), (1.0, False)])
def test_a_turning_foot_takes_its_yaw_from_its_yaw_joint(grip, stalled):
    arm = math.radians(30.0)
    foot = SlippingFoot(arm, grip, stalled)
    start = np.array([1.0, 2.0, arm])
    pose = RobotPose(front=start)
    rear0 = pose.rear.copy()
    spin = FootSpin(pose, Foot.FRONT, goal_rad=-math.radians(60.0))
    for _ in range(20000):
        if spin.done:
            break
        foot.apply(spin.update(foot.obs()).wheel_speed_rad_s)
    assert spin.done
    # the foot really turned 60 deg counter-clockwise (truth), and the estimate says so
    assert math.degrees(foot.yaw - arm) == pytest.approx(60.0, abs=0.5)
    assert pose.front[2] == pytest.approx(foot.yaw, abs=1e-9)
    assert pose.front[:2] == pytest.approx(start[:2], abs=1e-12)  # turned in place
    assert pose.rear == pytest.approx(rear0, abs=1e-9)  # the arm and rear foot stood still
