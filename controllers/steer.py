"""Articulated steering in mobile mode: each foot a differential drive, the yaw joints the hitch.

With about 1 kN of magnet preload the rigid 0.71 m robot cannot skid-steer, but each foot can
turn about its own centre without skidding (its two wheels sit on its centre line), and the arm's
yaw joints at the feet (joint1 at the front foot, joint6 at the rear foot) let the feet point
their own ways. So the robot drives like a tractor and a trailer hitched at the trailer's axle:
the *lead* foot follows the path, the other foot follows the lead's hitch point with its yaw joint
held at zero, and the lead foot's yaw joint is commanded to the angle the wheels are making.

Kinematics (arm straight, joints 2-5 at home; arm heading psi_a = psi_front + q1 points from the
rear foot to the front foot, L = the foot spacing; psi_rear = psi_a + q6):

- front leads at speed v (along its heading): the rear follows at v cos(-q1), the arm turns at
  v sin(-q1) / L, and dq1/dt = omega_arm - omega_front;
- rear leads (driving backwards): the front follows at v cos(q6), the arm turns at
  -v sin(q6) / L, and dq6/dt = omega_rear - omega_arm.

`RobotPose` keeps the front foot's pose (x, y, yaw) in the map frame from its wheel encoders and
the rear foot's from the arm's forward kinematics; after a step that moved the front foot it is
re-anchored on the rear foot. `LineDrive` follows a straight line with either foot leading (pure
pursuit on the lead foot) and stops at a point along it or in front of the steel's edge;
`FootSpin` turns one foot in place until its yaw joint reaches a goal, the arm standing still.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.hardware import Command, MagnetMode, Observation
from controllers.kinematics import ArmKinematics, Foot, home_arm
from controllers.robot import RobotGeometry

U = MagnetMode.UNTOUCHED
MOBILE = (U, U)


def wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    return float(-((-angle + np.pi) % (2 * np.pi) - np.pi))


def foot_wheels(v: float, omega: float, geo: RobotGeometry) -> tuple[float, float]:
    """(left, right) wheel speeds [rad/s] that move a foot at v [m/s] and turn it at omega."""
    half = geo.track_m / 2
    return (v - omega * half) / geo.wheel_radius_m, (v + omega * half) / geo.wheel_radius_m


@dataclass(frozen=True)
class SteerConfig:
    speed_m_s: float = 0.1
    min_speed_m_s: float = 0.004
    slow_gain_per_s: float = 2.0  # speed = gain * remaining distance near the stop point
    lookahead_m: float = 0.12
    stop_tolerance_m: float = 0.004
    accel_m_s2: float = 0.15  # speed changes gently: a jolt pitches a foot (wheels mid-foot)
    spin_rad_s: float = 0.4  # below the servos' 0.5 rad/s, so the hitch joint keeps up
    spin_accel_rad_s2: float = 0.6
    spin_gain_per_s: float = 3.0
    spin_tolerance_rad: float = 0.006
    hitch_lead_s: float = 0.04  # the yaw joint is commanded this far ahead of where it is
    guard_ahead_m: float = 0.03
    max_wheel_rad_s: float = 8.0


class RobotPose:
    """Both feet's planar poses in the map frame: front from odometry, rear from kinematics."""

    def __init__(
        self,
        front: tuple[float, float, float] = (0.0, 0.0, 0.0),
        geometry: RobotGeometry | None = None,
        kinematics: ArmKinematics | None = None,
    ):
        self.front = np.asarray(front, float)
        self.geo = geometry or RobotGeometry()
        self.kin = kinematics or ArmKinematics()
        self.q = home_arm()
        self._enc: np.ndarray | None = None
        self.frozen = False  # True while the front foot is off the ground

    def update(self, obs: Observation) -> None:
        self.q = np.asarray(obs.joint_pos_rad, float)
        enc = np.asarray(obs.feet[0].wheel_angle_rad, float)
        if self._enc is not None and not self.frozen:
            d = (enc - self._enc) * self.geo.wheel_radius_m
            ds, dth = (d[0] + d[1]) / 2, (d[1] - d[0]) / self.geo.track_m
            x, y, th = self.front
            mid = th + dth / 2
            self.front = np.array([x + ds * np.cos(mid), y + ds * np.sin(mid), wrap(th + dth)])
        self._enc = enc

    def _rear_in_front(self, q: np.ndarray) -> tuple[np.ndarray, float]:
        t = self.kin.front_to_rear(q)
        return t[:2, 3], float(np.arctan2(t[1, 0], t[0, 0]))

    @property
    def rear(self) -> np.ndarray:
        rel, yaw = self._rear_in_front(self.q)
        x, y, th = self.front
        c, s = np.cos(th), np.sin(th)
        return np.array([x + c * rel[0] - s * rel[1], y + s * rel[0] + c * rel[1], wrap(th + yaw)])

    def foot(self, foot: Foot) -> np.ndarray:
        return self.front.copy() if foot is Foot.FRONT else self.rear

    def anchor_on_rear(self, rear: np.ndarray) -> None:
        """Place the front foot from a rear foot that did not move and the current joints."""
        rel, yaw = self._rear_in_front(self.q)
        th = wrap(rear[2] - yaw)
        c, s = np.cos(th), np.sin(th)
        self.front = np.array(
            [rear[0] - (c * rel[0] - s * rel[1]), rear[1] - (s * rel[0] + c * rel[1]), th]
        )

    @property
    def midpoint(self) -> np.ndarray:
        """The footprint pose (planners.footprint): midway between the feet, along the arm."""
        f, r = self.front, self.rear
        heading = np.arctan2(f[1] - r[1], f[0] - r[0])
        return np.array([(f[0] + r[0]) / 2, (f[1] + r[1]) / 2, heading])


def _hitched(
    lead: Foot,
    v_lead: float,
    omega_lead: float,
    q: np.ndarray,
    geo: RobotGeometry,
    dt: float,
    settle_per_s: float = 1.0,
) -> tuple[tuple[float, ...], np.ndarray]:
    """Wheel speeds (4) and joint targets (6) for the lead foot's (v, omega), the other following.

    Both feet's headings relative to the arm (phi_front = -q1, phi_rear = q6) enter: the arm
    stays rigid along itself (v_front cos phi_front = v_rear cos phi_rear) and turns at
    (v_front sin phi_front - v_rear sin phi_rear) / L. The trailing foot turns with the arm plus
    `settle_per_s` times its own offset, so its yaw joint eases back to zero; both yaw joints
    are commanded to where the wheels are taking them, so servos and wheels never fight.
    """
    L = geo.foot_spacing_m
    target = home_arm().copy()
    phi_f, phi_r = -q[0], q[5]
    if lead is Foot.FRONT:
        v_f, w_f = v_lead, omega_lead
        v_r = v_f * np.cos(phi_f) / np.cos(phi_r)
        w_arm = (v_f * np.sin(phi_f) - v_r * np.sin(phi_r)) / L
        w_r = w_arm - settle_per_s * phi_r
    else:
        v_r, w_r = v_lead, omega_lead
        v_f = v_r * np.cos(phi_r) / np.cos(phi_f)
        w_arm = (v_f * np.sin(phi_f) - v_r * np.sin(phi_r)) / L
        w_f = w_arm - settle_per_s * phi_f
    target[0] = q[0] + (w_arm - w_f) * dt  # q1 = psi_arm - psi_front
    target[5] = q[5] + (w_r - w_arm) * dt  # q6 = psi_rear - psi_arm
    front = foot_wheels(v_f, w_f, geo)
    rear = foot_wheels(v_r, w_r, geo)
    return (*front, *rear), target


class LineDrive:
    """Drive the `lead` foot along the line through `origin` with unit `direction` to `stop_at`.

    `stop_at` is the distance along the line where the lead foot's centre should stop; the lead
    moves along +direction (front leading: forwards; rear leading: backwards). Before every tick
    both feet's poses `guard_ahead_m` further on are checked with `footprint_ok(front, rear)`
    (each (x, y, yaw), with its own heading); a foot off the steel stops the drive (`blocked`).
    """

    def __init__(
        self,
        pose: RobotPose,
        lead: Foot,
        origin: np.ndarray,
        direction: np.ndarray,
        stop_at: float,
        footprint_ok: Callable[[np.ndarray, np.ndarray], bool],
        config: SteerConfig | None = None,
        control_period_s: float = 0.02,
    ):
        self.pose = pose
        self.lead = lead
        self.origin = np.asarray(origin, float)[:2]
        d = np.asarray(direction, float)[:2]
        self.direction = d / np.linalg.norm(d)
        self.stop_at = float(stop_at)
        self.footprint_ok = footprint_ok
        self.cfg = config or SteerConfig()
        self.dt = control_period_s
        self.done = False
        self.blocked = False
        self.travelled_m = 0.0
        self._v = 0.0

    def remaining(self) -> float:
        p = self.pose.foot(self.lead)[:2]
        return self.stop_at - float((p - self.origin) @ self.direction)

    def update(self, obs: Observation) -> Command:
        cfg, geo = self.cfg, self.pose.geo
        self.pose.update(obs)
        hold = Command(joint_target_rad=tuple(_straight(obs)), magnet_modes=MOBILE)
        if self.done:
            return hold
        remaining = self.remaining()
        if remaining <= cfg.stop_tolerance_m:
            self.done = True
            return hold
        shift = np.r_[min(cfg.guard_ahead_m, remaining) * self.direction, 0.0]
        if not self.footprint_ok(self.pose.front + shift, self.pose.rear + shift):
            self.blocked = self.done = True
            return hold
        lead = self.pose.foot(self.lead)
        sign = 1.0 if self.lead is Foot.FRONT else -1.0
        motion = lead[2] if sign > 0 else lead[2] + np.pi
        along = float((lead[:2] - self.origin) @ self.direction)
        goal = self.origin + self.direction * min(along + cfg.lookahead_m, self.stop_at)
        dx, dy = goal - lead[:2]
        if np.hypot(dx, dy) < 0.03:  # close to the stop point: aim along the line instead
            dx, dy = self.direction * 0.05
        local_y = -np.sin(motion) * dx + np.cos(motion) * dy
        curvature = 2.0 * local_y / max(dx * dx + dy * dy, 1e-6)
        v = float(np.clip(cfg.slow_gain_per_s * remaining, cfg.min_speed_m_s, cfg.speed_m_s))
        v = self._v = min(v, self._v + cfg.accel_m_s2 * self.dt)
        omega = float(np.clip(v * curvature, -cfg.spin_rad_s, cfg.spin_rad_s))
        wheels, target = _hitched(
            self.lead, sign * v, omega, np.asarray(obs.joint_pos_rad), geo, cfg.hitch_lead_s
        )
        wheels = np.clip(wheels, -cfg.max_wheel_rad_s, cfg.max_wheel_rad_s)
        self.travelled_m += v * self.dt
        return Command(tuple(float(w) for w in wheels), tuple(target), MOBILE)


def _straight(obs: Observation) -> np.ndarray:
    """Hold the arm where its yaw joints are, everything else at home."""
    q = home_arm().copy()
    measured = np.asarray(obs.joint_pos_rad, float)
    q[0], q[5] = measured[0], measured[5]
    return q


class FootSpin:
    """Turn one foot in place until its yaw joint (joint1 front, joint6 rear) reaches `goal`.

    The arm keeps its heading: the foot turns under it while the joint follows the wheels. So
    the pose estimate takes the turning foot's yaw from its yaw joint, not from its wheels: the
    front foot's (x, y) stays where the turn began and its yaw is the arm's heading there minus
    q1 (the rear foot's comes from q6 through the arm's kinematics as always). A wheel that
    slips or stalls (a turning foot's corner against the side of a raised member beyond the
    steel's end: seed 5 of the default span) had made odometry count turns the foot never made,
    117 deg of yaw against 0 after one such turn, and the drive after it was stopped by the
    edge guard where the robot was not.
    """

    def __init__(
        self,
        pose: RobotPose,
        foot: Foot,
        goal_rad: float = 0.0,
        config: SteerConfig | None = None,
    ):
        self.pose = pose
        self.foot = foot
        self.goal = float(goal_rad)
        self.cfg = config or SteerConfig()
        self.done = False
        self._rate = 0.0
        self.dt = 0.02
        self._start: tuple[np.ndarray, float] | None = None  # front (x, y), arm heading

    def _hold_pose(self, q: np.ndarray) -> None:
        """The front foot where the turn began; its yaw from joint1 under the still arm."""
        front = self.pose.front
        if self._start is None:
            self._start = front[:2].copy(), float(front[2] + q[0])
        xy, arm = self._start
        self.pose.front = np.array([xy[0], xy[1], wrap(arm - q[0])])

    def update(self, obs: Observation) -> Command:
        cfg, geo = self.cfg, self.pose.geo
        self.pose.update(obs)
        q = np.asarray(obs.joint_pos_rad, float)
        self._hold_pose(q)
        target = _straight(obs)
        j = 0 if self.foot is Foot.FRONT else 5
        error = self.goal - q[j]
        if abs(error) <= cfg.spin_tolerance_rad:
            self.done = True
            return Command(joint_target_rad=tuple(target), magnet_modes=MOBILE)
        rate = float(np.clip(cfg.spin_gain_per_s * error, -cfg.spin_rad_s, cfg.spin_rad_s))
        step = cfg.spin_accel_rad_s2 * self.dt
        rate = self._rate = float(np.clip(rate, self._rate - step, self._rate + step))
        # front: q1 = psi_arm - psi_front, so the foot turns at -rate; rear: q6 = psi_rear - psi_arm
        omega = -rate if self.foot is Foot.FRONT else rate
        target[j] = q[j] + rate * cfg.hitch_lead_s
        left, right = foot_wheels(0.0, omega, geo)
        wheels = (left, right, 0.0, 0.0) if self.foot is Foot.FRONT else (0.0, 0.0, left, right)
        return Command(wheels, tuple(target), MOBILE)
