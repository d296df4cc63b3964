"""Differential IK of the swinging foot with mink, one control tick at a time.

The task is the swinging foot's pose in the base foot's frame: a `FrameTask` on the rear foot
when the front foot is the base (the kinematic model's root), a `RelativeFrameTask` of the front
foot with respect to the rear foot when the rear foot is the base. A `PostureTask` toward the
mobile pose regularises the redundancy; `ConfigurationLimit` and `VelocityLimit` (0.5 rad/s,
the servos' speed) bound every step; the QP is solved by daqp. `reach()` runs the same IK to
convergence offline: the feasibility test done before any magnet changes.

Offline the only limits are the joint ranges and a step of at most `reach_step_rad` per joint,
so each iteration's QP is a 6-variable quadratic with box bounds: `reach()` assembles it from
the same mink tasks (the H and c `mink.solve_ik` would build) and solves it with `box_qp`, an
exact active-set method, without qpsolvers' overhead per iteration. Departures from running
`step()` to convergence, each measured on poses of random joint vectors and on every reach
query of 40 `jump-random` trials: the step bound, and a step kept only if it lowers the task's
weighted error (else halved, up to `reach_halvings` times; none lowers it: a local minimum,
the seed ends): full Gauss-Newton steps of up to 4 rad wandered across branches or cycled
between two poses around a reachable target, found or not by the iteration the budget ended
on; a seed also ends once its error has not improved 1 % for `reach_stall_iterations` (a
failing seed ran all 120 iterations: about 9 in 10 of the offline iterations); the result is
the best iterate, not the last.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mink
import numpy as np
from numpy.linalg import _umath_linalg

from controllers.kinematics import JOINTS, ArmKinematics, Foot, home_arm

_EYE4 = np.eye(4)
_SOLVE1 = _umath_linalg.solve1  # np.linalg.solve's own ufunc for one right-hand side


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
    reach_step_rad: float = 0.5  # reach(): at most this per joint and iteration
    reach_stall_iterations: int = 12  # reach(): a seed ends after this many without 1 % better
    reach_halvings: int = 4  # reach(): a step that does not lower the error is halved this often


@dataclass(frozen=True)
class ReachResult:
    reachable: bool
    q: np.ndarray  # (6,) the joint solution found
    position_error_m: float
    orientation_error_rad: float


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Position [m] and rotation angle [rad] between two (4, 4) poses."""
    d = a[:3, 3] - b[:3, 3]
    dp = math.sqrt(d.dot(d))  # np.linalg.norm's own arithmetic for a vector, without its checks
    cos = ((a[:3, :3].T @ b[:3, :3]).trace() - 1.0) / 2.0
    return dp, float(np.arccos(min(max(cos, -1.0), 1.0)))


def _solve(a: np.ndarray, b: np.ndarray) -> list[float]:
    """`np.linalg.solve(a, b).tolist()` for one matrix and one vector, without the wrapper's
    cost per call: the same LAPACK routine through the same ufunc, so the same result bit for
    bit; a singular matrix (a result not finite) goes through `np.linalg.solve` to raise as it
    does."""
    x = _SOLVE1(a, b, signature="dd->d").tolist()
    if not math.isfinite(sum(x)):
        return np.linalg.solve(a, b).tolist()
    return x


def _clip(v: float, lo: float, hi: float) -> float:
    """`np.clip` of one coordinate against array bounds: a tie (0.0 against -0.0 too) takes
    the bound, NaN stays NaN."""
    v = v if v > lo or v != v else lo
    return v if v < hi or v != v else hi


def box_qp(
    H: np.ndarray, c: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_iterations: int = 50
) -> np.ndarray:
    """argmin of 1/2 x^T H x + c^T x subject to lower <= x <= upper, shape (n,).

    H (n, n) symmetric positive definite, lower <= upper. A primal active-set method on the
    bounds (Nocedal & Wright, Algorithm 16.3), started from the unconstrained minimum clipped
    into the box with the clipped coordinates held at their bounds: each iteration minimises
    over the free coordinates, stops at the first bound in the way and holds it, or, at the
    minimum of the face, releases the held bound whose multiplier has the wrong sign. Exact
    up to rounding; with six variables it ends within a few iterations (the cap only guards
    against cycling on degenerate faces, and what it returns is still inside the box).

    The linear algebra (solves, H @ x) is numpy's; the bookkeeping on six coordinates is done
    on Python floats, whose arithmetic is the same IEEE double arithmetic: the result is the
    same, bit for bit, as the same method written with numpy arrays throughout (about 4 times
    the time, all of it numpy's overhead per call on arrays this small).
    """
    n = len(c)
    x = _solve(H, -c)
    lo, hi = lower.tolist(), upper.tolist()
    side = [-1 if v < l else (1 if v > h else 0) for v, l, h in zip(x, lo, hi, strict=True)]
    x = [_clip(v, l, h) for v, l, h in zip(x, lo, hi, strict=True)]
    if not any(side):
        return np.array(x)
    for _ in range(max_iterations):
        free = [i for i in range(n) if side[i] == 0]
        g = (H @ np.array(x) + c).tolist()
        p = [0.0] * n
        if len(free) == n:
            p = _solve(H, -np.array(g))
        elif free:
            idx = np.array(free)
            sub = _solve(H[idx[:, None], idx], -np.array([g[i] for i in free]))
            for i, v in zip(free, sub, strict=True):
                p[i] = v
        alpha, block, block_side = 1.0, -1, 0
        for i in free:
            xi, pi = x[i], p[i]
            if pi < 0.0 and xi + pi < lo[i]:
                t, bound = (lo[i] - xi) / pi, -1
            elif pi > 0.0 and xi + pi > hi[i]:
                t, bound = (hi[i] - xi) / pi, 1
            else:
                continue
            if t < alpha:
                alpha, block, block_side = t, i, bound
        x = [xi + alpha * pi for xi, pi in zip(x, p, strict=True)]
        if block >= 0:
            side[block] = block_side
            x[block] = lo[block] if block_side < 0 else hi[block]
            continue
        # the minimum on this face: a held bound may go if the objective pulls off it
        g = (H @ np.array(x) + c).tolist()
        # the gradient into each held bound (its multiplier; > 0: it pushes into the bound)
        pull = [-gi * s if s else math.inf for gi, s in zip(g, side, strict=True)]
        k = min(range(n), key=pull.__getitem__)  # the first of the smallest, as np.argmin
        if pull[k] >= -1e-12 * max(1.0, max(abs(gi) for gi in g)):
            break
        side[k] = 0
    return np.array([_clip(v, l, h) for v, l, h in zip(x, lo, hi, strict=True)])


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
        self._qp_damping = 1e-12  # mink.solve_ik's default damping on the diagonal
        self._rear_body = model.body(Foot.REAR.body).id
        # reach()'s QP, assembled in place: the stacked weighted Jacobians (task, posture) and
        # errors; the posture rows are its cost times the identity, as mink weights them
        nv = model.nv
        self._W = np.zeros((6 + nv, nv))
        self._W[6:] = self.posture.cost[:, None] * self.posture.compute_jacobian(self.configuration)
        self._errors = np.zeros(6 + nv)
        self._diagonal = (np.arange(nv), np.arange(nv))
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
        """Run the IK to convergence from q0; reachable if it gets within the tolerances.

        Iterates until within a quarter of the tolerances, `iterations` are spent, no step
        lowers the task error, or the error (the larger of its position and angle parts, each
        over its tolerance) has not improved by 1 % for `reach_stall_iterations`; the result
        is the best iterate.
        """
        cfg = self.config
        margin = cfg.limit_margin_rad
        q = np.clip(
            np.asarray(q0, float), self.kin.range[:, 0] + margin, self.kin.range[:, 1] - margin
        )
        task = self.tasks[base]
        task.set_target(mink.SE3.from_matrix(target))
        self.configuration.update(q)
        merit = self._merit(task)
        best_q, best, best_score, best_k = q, (np.inf, np.inf), np.inf, 0
        for k in range(iterations + 1):  # the configuration is at q
            dp, dr = pose_error(self._swing_in_base(base), target)
            score = max(dp / tolerance_m, dr / tolerance_rad)
            if score < best_score:
                if score < 0.99 * best_score:
                    best_k = k
                best_q, best, best_score = q, (dp, dr), score
            if score < 0.25 or k == iterations or k - best_k >= cfg.reach_stall_iterations:
                break
            dq = self._offline_step(q, task)
            for _ in range(cfg.reach_halvings + 1):
                self.configuration.update(q + dq)
                trial = self._merit(task)
                if trial < merit:
                    break
                dq = 0.5 * dq  # still inside the box: it holds 0
            else:
                break  # no step lowers the error: a local minimum
            q, merit = q + dq, trial
        dp, dr = best
        ok = dp < tolerance_m and dr < tolerance_rad and self.kin.within_limits(best_q)
        return ReachResult(bool(ok), best_q, dp, dr)

    def _offline_step(self, q: np.ndarray, task) -> np.ndarray:
        """The joint displacement (6,) of one offline iteration from q (the configuration
        already at q): mink's QP for [task, posture] within the joint ranges, solved exactly.

        The posture task's part is mink's own arithmetic written out (its Jacobian is the
        identity, its error q minus the target for hinge joints): the same numbers, without
        the generic path's cost per call (`test_an_offline_iteration_is_minks_qp_solved_by_daqp`).
        """
        w, e, mu = task.compute_qp_residual(self.configuration)
        posture = self.posture
        e_posture = posture.cost * (-posture.gain * (q - posture.target_q))
        mu = 0.0 + mu + posture.lm_damping * float(e_posture @ e_posture)
        W, errors = self._W, self._errors
        W[:6] = w
        errors[:6] = e
        errors[6:] = e_posture
        H = W.T @ W
        H[self._diagonal] += self._qp_damping + mu
        c = -(errors @ W)
        limit, r = self._offline_limits[0], self.config.reach_step_rad
        lower = np.maximum(limit.gain * (limit.lower - q), -r)
        upper = np.minimum(limit.gain * (limit.upper - q), r)
        return box_qp(H, c, lower, upper)

    def _merit(self, task) -> float:
        """The task's cost-weighted squared error at the configuration (what the QP lowers)."""
        e = task.cost * task.compute_error(self.configuration)
        return float(e @ e)

    def _swing_in_base(self, base: Foot) -> np.ndarray:
        """The swinging foot's pose in the base frame from the configuration's kinematics
        (the front foot is the model's root, at the origin); `invert`'s arithmetic."""
        data = self.configuration.data
        t = _EYE4.copy()
        t[:3, :3] = data.xmat[self._rear_body].reshape(3, 3)
        t[:3, 3] = data.xpos[self._rear_body]
        if base is Foot.FRONT:
            return t
        out = _EYE4.copy()
        out[:3, :3] = t[:3, :3].T
        out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
        return out
