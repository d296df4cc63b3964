"""The inch-worm jump's settings (`JumpConfig`) and phases (`Phase`; `controllers.switching`
gives each its letter in Fig. 5.4 of the thesis), shared by `controllers.inchworm` and the
modules it is made of."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from controllers.reach import APPROACH_M


@dataclass(frozen=True)
class JumpConfig:
    # adhesion is confirmed when the array is touched, its gap at most `confirm_gap_m` and its
    # contact force at least `confirm_force_n` for `confirm_ticks` ticks in a row: one tick at
    # 300 N can be an edge of a tilted foot, which then lets go when the other foot lifts
    confirm_force_n: float = 600.0
    confirm_gap_m: float = 0.0012
    confirm_ticks: int = 5
    contact_gap_m: float = 0.002
    contact_force_n: float = 150.0  # or this much contact force: touching (maybe on an edge)
    confirm_timeout_s: float = 2.0
    press_m: float = 0.004  # after contact the foot is pressed this far into the surface
    untouch_wait_s: float = 0.3
    release_wait_s: float = 0.7
    lift_m: float = 0.06  # or less where the stretched arm cannot reach it (`_lift_height`)
    approach_m: float = APPROACH_M
    clearance_m: float = 0.07  # the transfer ends this far out along the target's normal
    min_transfer_m: float = 0.02  # or, where the descent line is shorter, as low as this
    via_tolerance_m: float = 0.02  # the transfer's via pose counts as passed this close
    via_grace_s: float = 2.0
    approach_tolerance_m: float = 0.01  # the approach pose counts as reached this close, late
    cart_speed_m_s: float = 0.12
    rot_speed_rad_s: float = 0.45
    descend_speed_m_s: float = 0.03
    descend_overshoot_m: float = 0.02
    return_reach_m: float = 0.06  # a return may go on down this much past its overshoot
    contact_grace_s: float = 0.3  # a descent line's end is held this long before aborting
    segment_timeout_s: float = 12.0
    settle_s: float = 0.6
    drive_speed_m_s: float = 0.08
    drive_accel_m_s2: float = 0.2
    peel_fraction: float = 0.55  # base force below this share of its force at clamping: stop
    peel_gap_m: float = 0.0015
    peel_ticks: int = 2  # consecutive ticks: a real peel builds up, a transient does not
    # a segment's reference pose advances only while the IK follows it this closely: where the
    # arm's joints saturate at 0.5 rad/s (near a singular or folded pose) the foot keeps to
    # the straight line and its orientation instead of cutting the corner
    track_lag_m: float = 0.003
    track_lag_rad: float = 0.017
    transfer_speed_rad_s: float = 0.4  # joint-space transfer: the fastest joint's speed
    surface_margin_m: float = 0.025  # a transfer's foot stays this far out of the steel
    turn_clearance_m: float = 0.12  # a foot turning to face the target does so this far off it
    feet_margin_m: float = 0.01  # a transfer's foot keeps this far from the other foot
    # joint-space path search (RRT-connect) when no via clears: a rear foot crossing from the
    # slab to the far side of the front foot on a wall took 4,400-10,700 iterations (jump-random
    # seeds 1812265911, 456021552, 2129353160, 2093173102); a search that ends sooner is the same
    search_iterations: int = 12000
    search_step_rad: float = 0.3
    search_resolution_rad: float = 0.05  # a leg is checked this densely
    lift_more_m: float = 0.08  # a transfer may first rise this much higher above its lift-off
    goal_margin_m: float = 0.01  # a step's target moved off the plan keeps this inside steel
    pull_in_m: float = 0.015  # an unreachable target may come this much nearer the other foot
    shift_m: float = 0.02  # or, still unreachable, move this much across its face


class Phase(enum.Enum):
    DRIVE = "drive"
    CLAMP = "clamp"
    RELEASE = "release"
    LIFT = "lift"
    TRANSFER = "transfer"
    APPROACH = "approach"
    DESCEND = "descend"
    CONFIRM = "confirm"
    MOBILE = "mobile"
    RETURN = "return"
    DONE = "done"
