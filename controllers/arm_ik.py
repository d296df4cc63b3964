"""Differential IK of the swinging foot with mink, one control tick at a time.

The task is the swinging foot's pose in the base foot's frame: a `FrameTask` on the rear foot
when the front foot is the base (the kinematic model's root), a `RelativeFrameTask` of the front
foot with respect to the rear foot when the rear foot is the base. A `PostureTask` toward the
mobile pose regularises the redundancy; `ConfigurationLimit` and `VelocityLimit` (0.5 rad/s,
the servos' speed) bound every step; the QP is solved by daqp. `reach()` runs the same IK to
convergence offline: the feasibility test done before any magnet changes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mink
import numpy as np

from controllers.kinematics import JOINTS, ArmKinematics, Foot, home_arm


@dataclass(frozen=True)
class IKConfig:
    position_cost: float = 1.0
    orientation_cost: float = 0.3
    posture_cost: float = 1e-3
    gain: float = 1.0
    lm_damping: float = 1e-4
    max_speed_rad_s: float = 0.5
    limit_margin_rad: float = 0.02
    solver: str = "daqp"


@dataclass(frozen=True)
class ReachResult:
    reachable: bool
    q: np.ndarray  # (6,) the joint solution found
    position_error_m: float
    orientation_error_rad: float


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Position [m] and rotation angle [rad] between two (4, 4) poses."""
    dp = float(np.linalg.norm(a[:3, 3] - b[:3, 3]))
    cos = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
    return dp, float(np.arccos(np.clip(cos, -1.0, 1.0)))


class ArmIK:
    """mink IK on the controllers' kinematic model."""

    def __init__(self, kinematics: ArmKinematics | None = None, config: IKConfig | None = None):
        self.kin = kinematics or ArmKinematics()
        self.config = config or IKConfig()
        cfg = self.config
        model = self.kin.model
        self.configuration = mink.Configuration(model)
        self.tasks = {
            Foot.FRONT: mink.FrameTask(
                "rear_foot",
                "body",
                position_cost=cfg.position_cost,
                orientation_cost=cfg.orientation_cost,
                gain=cfg.gain,
                lm_damping=cfg.lm_damping,
            ),
            Foot.REAR: mink.RelativeFrameTask(
                "front_foot",
                "body",
                "rear_foot",
                "body",
                position_cost=cfg.position_cost,
                orientation_cost=cfg.orientation_cost,
                gain=cfg.gain,
                lm_damping=cfg.lm_damping,
            ),
        }
        self.posture = mink.PostureTask(model, cost=cfg.posture_cost)
        self.posture.set_target(home_arm())
        position_limit = mink.ConfigurationLimit(
            model, min_distance_from_limits=cfg.limit_margin_rad
        )
        self.limits = [
            position_limit,
            mink.VelocityLimit(model, {j: cfg.max_speed_rad_s for j in JOINTS}),
        ]
        self._offline_limits = [position_limit]
        self.failures = 0  # ticks on which the QP had no solution (the arm held still)
        self.tick_ms: list[float] = []  # wall time of each control-tick step (reach() excluded)

    def step(
        self, q: np.ndarray, base: Foot, target: np.ndarray, dt: float, limits: list | None = None
    ) -> np.ndarray:
        """Joint targets one tick `dt` [s] ahead, moving the swing foot toward `target`.

        `target` is the swing foot's desired pose in the base foot frame, (4, 4).
        """
        start = time.perf_counter()
        try:
            return self._step(q, base, target, dt, limits)
        finally:
            if limits is None:  # a control tick's step, not one of reach()'s iterations
                self.tick_ms.append((time.perf_counter() - start) * 1000.0)

    def _step(self, q, base, target, dt, limits) -> np.ndarray:
        # inside the limits by their margin: a joint left within it (a foot landed with a yaw
        # joint at 2.96 of its 2.97 rad) makes every QP infeasible and the arm would hold there
        margin = self.config.limit_margin_rad
        q = np.clip(
            np.asarray(q, float), self.kin.range[:, 0] + margin, self.kin.range[:, 1] - margin
        )
        self.configuration.update(q)
        task = self.tasks[base]
        task.set_target(mink.SE3.from_matrix(target))
        try:
            velocity = mink.solve_ik(
                self.configuration,
                [task, self.posture],
                dt,
                self.config.solver,
                limits=self.limits if limits is None else limits,
            )
        except mink.NoSolutionFound:  # infeasible limits this tick (e.g. a joint at its stop)
            self.failures += 1
            return q  # hold: the next tick's QP starts from the same, safe configuration
        return q + velocity * dt

    def reach(
        self,
        q0: np.ndarray,
        base: Foot,
        target: np.ndarray,
        iterations: int = 120,
        tolerance_m: float = 0.004,
        tolerance_rad: float = 0.03,
    ) -> ReachResult:
        """Run the IK to convergence from q0; reachable if it ends within the tolerances."""
        q = np.asarray(q0, float).copy()
        for _ in range(iterations):  # offline: no speed limit, only the joint ranges
            q = self.step(q, base, target, 0.1, limits=self._offline_limits)
            dp, dr = pose_error(self.kin.swing_in_base(q, base), target)
            if dp < tolerance_m * 0.25 and dr < tolerance_rad * 0.25:
                break
        dp, dr = pose_error(self.kin.swing_in_base(q, base), target)
        ok = dp < tolerance_m and dr < tolerance_rad and self.kin.within_limits(q)
        return ReachResult(bool(ok), q, dp, dr)
