"""The jump planner's reach test: can the swing foot get to a pose, and its approach, by IK?

`planners.jump` asks `reach(swing, base_pose, swing_pose)` of every step it considers; this is
the robot's answer, from the same mink IK the executor tracks with (`controllers.arm_ik`), run
to convergence offline before any magnet changes.

The planner asks the same step more than once (a front landing is tried against several rear
placements; a quarter of the queries of a `jump-random` trial repeat an earlier one), so the
answers are kept per relative pose: the answer depends on nothing else.
"""

from __future__ import annotations

import numpy as np

from controllers.arm_ik import ArmIK
from controllers.kinematics import Foot, home_arm, invert
from controllers.robot import RobotGeometry

APPROACH_M = 0.05  # the approach pose is this far above the target along its normal
# offsets from the mobile pose the IK starts from (the mobile pose itself is a singular
# configuration for bringing the feet closer)
IK_SEEDS = (
    np.zeros(6),
    np.array([0.6, 0.0, -1.2, 1.2, 0.0, -0.6]),
    np.array([-0.6, 0.0, 1.2, -1.2, 0.0, 0.6]),
    np.array([0.0, 0.4, 0.0, 0.0, 0.4, 0.0]),
    np.array([0.0, -0.4, 0.0, 0.0, -0.4, 0.0]),
)


class IKReach:
    """`reach(swing, base_pose, swing_pose)`: poses (4, 4) in the perception frame; true if
    the IK, from any of the seeds, puts the swing foot on the pose and then on its approach."""

    SEEDS = IK_SEEDS

    def __init__(self, ik: ArmIK, approach_m: float = APPROACH_M):
        self.ik = ik
        self.approach_m = approach_m
        self.home = home_arm()
        self.calls = 0
        self._answers: dict[tuple[Foot, bytes], bool] = {}
        geo = RobotGeometry()
        self.pillar_m = geo.foot_height_m + 0.02 + geo.arm_offsets_m[0]  # sole to joint 1
        self.span_m = float(sum(geo.arm_offsets_m[1:-1]))

    def __call__(self, swing: str, base_pose: np.ndarray, swing_pose: np.ndarray) -> bool:
        self.calls += 1
        base = Foot.REAR if swing == "front" else Foot.FRONT
        target = invert(base_pose) @ swing_pose
        key = (base, np.round(target, 9).tobytes())  # the same pose up to rounding noise
        if key not in self._answers:
            self._answers[key] = self._reach(base, target)
        return self._answers[key]

    def _reach(self, base: Foot, target: np.ndarray) -> bool:
        # necessary condition first: the pillar tops can be at most the span apart
        pillar = np.array([0.0, 0.0, self.pillar_m, 1.0])
        if np.linalg.norm((target @ pillar)[:3] - pillar[:3]) > self.span_m + 1e-3:
            return False
        above = target.copy()
        above[:3, 3] += self.approach_m * target[:3, 2]
        for seed in self.SEEDS:
            first = self.ik.reach(self.home + seed, base, target)
            if first.reachable and self.ik.reach(first.q, base, above).reachable:
                return True
        return False
