"""Pivot steps that begin with the arm bent, as a jump leaves it, checked on the twin's truth.

Truth: the feet's poses in the MuJoCo world (the controller's own estimate is not consulted),
the safety monitor and the guard in strict mode. A jump ends with the middle yaw joints 3 and 4
at about +-0.6 rad, the feet in line: a pivot from there must swing the foot by its angle from
where the foot really stands, not from where the straightened arm would put it.
"""

import math

import numpy as np
import pytest

from controllers.kinematics import ArmKinematics, Foot
from controllers.pivot import PivotStep
from controllers.steer import RobotPose
from tests.controllers.test_steer import _backend, _clean, _run

BEND_RAD = 0.6  # joints 3 and 4 at +-0.6 rad: the arm a jump leaves


def _bent_in_line() -> dict[str, float]:
    """Joints with 3 and 4 bent and 1, 6 turned so that the feet stand in line, parallel."""
    q = np.array([0.0, 0.0, BEND_RAD, -BEND_RAD, 0.0, 0.0])
    rel = ArmKinematics().front_to_rear(q)[:2, 3]
    theta = math.atan2(rel[1], -rel[0])  # the rear's bearing off straight behind
    return {"joint1": theta, "joint3": BEND_RAD, "joint4": -BEND_RAD, "joint6": -theta}


@pytest.mark.parametrize(
    ("base", "angle_deg"), [(Foot.FRONT, 0.0), (Foot.FRONT, 15.0), (Foot.REAR, -15.0)]
)
def test_a_pivot_from_a_bent_arm_swings_the_foot_from_where_it_stands(base, angle_deg):
    backend, truth, _ = _backend()
    backend.twin.reset(_bent_in_line())
    k_base, k_swing = int(base), 1 - int(base)
    b0, s0 = truth(k_base), truth(k_swing)
    rel = s0[:2] - b0[:2]
    # set up as a jump leaves it: the feet in line (truth), 2 cm nearer than the mobile 0.5 m
    assert abs(truth(1)[1] - truth(0)[1]) < 0.005 and abs(truth(1)[2] - truth(0)[2]) < 0.01
    assert np.linalg.norm(rel) < 0.49
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    bearing = np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
    expected = b0[:2] + 0.5 * bearing / np.linalg.norm(bearing)  # the arm straight: 0.5 m
    step = PivotStep(RobotPose(), base, a)
    obs = _run(backend, step)
    assert not step.failed, step.events[-1]
    assert np.linalg.norm(truth(k_base)[:2] - b0[:2]) < 0.005  # the base foot never moved
    assert np.linalg.norm(truth(k_swing)[:2] - expected) < 0.015
    # straight again, in mobile mode, both feet along the arm
    assert np.max(np.abs(np.asarray(obs.joint_pos_rad))) < 0.03
    f, r = truth(0), truth(1)
    heading = math.atan2(f[1] - r[1], f[0] - r[0])
    assert abs(math.remainder(f[2] - heading, 2 * math.pi)) < math.radians(1.5)
    assert abs(math.remainder(r[2] - heading, 2 * math.pi)) < math.radians(1.5)
    _clean(backend)
