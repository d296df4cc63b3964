"""`ara-sim bench control`: IK cost per control tick and wall time per jump, against limits.

`ik_ms_median`: one mink IK step (the swing foot's FrameTask, posture, configuration and
velocity limits, daqp) on targets along a jump, against the 1 ms per-tick limit.
`reach_ms_median`: one offline `ArmIK.reach` from the mobile pose (the planner's and executor's
feasibility test), on poses of joint vectors drawn over the whole ranges, half of which one
seed does not find (a refusal is the costly case); `reach_found` says how many were found.
`jump_wall_s_median`: wall time of whole `jump-perpendicular` trials (planning included) on one
core, against the 5 s limit; their success rate is reported beside it (Wilson 95 % interval).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from ara_sim.scenarios import RunOptions, get
from controllers.arm_ik import ArmIK
from controllers.kinematics import Foot, home_arm

IK_LIMIT_MS = 1.0
JUMP_LIMIT_S = 5.0


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return float(centre - half), float(centre + half)


def run(quick: bool = False) -> dict:
    ik = ArmIK()
    rng = np.random.default_rng(0)
    times = []
    for _ in range(50 if quick else 400):
        q = home_arm() + rng.uniform(-0.5, 0.5, 6)
        target = ik.kin.swing_in_base(home_arm() + rng.uniform(-0.8, 0.8, 6), Foot.REAR)
        t = time.perf_counter()
        ik.step(q, Foot.REAR, target, 0.02)
        times.append((time.perf_counter() - t) * 1000.0)
    ik_ms = statistics.median(times)
    reach_times, found = [], 0
    lo, hi = ik.kin.range[:, 0] + 0.05, ik.kin.range[:, 1] - 0.05
    poses, home = (20 if quick else 100), home_arm()
    for k in range(poses):
        base = Foot(k % 2)
        target = ik.kin.swing_in_base(rng.uniform(lo, hi), base)
        t = time.perf_counter()
        found += ik.reach(home, base, target).reachable
        reach_times.append((time.perf_counter() - t) * 1000.0)
    trials = 3 if quick else 20
    walls, wins = [], 0
    scenario = get("jump-perpendicular")
    for seed in range(trials):
        result = scenario.run(RunOptions(seed=seed))
        walls.append(result["wall_time_s"])
        wins += int(result["success"])
    low, high = wilson(wins, trials)
    jump_s = statistics.median(walls)
    return {
        "ik_ms_median": ik_ms,
        "ik_limit_ms": IK_LIMIT_MS,
        "ik_vs_limit": ik_ms / IK_LIMIT_MS,
        "reach_ms_median": statistics.median(reach_times),
        "reach_poses": poses,
        "reach_found": found,
        "jump_wall_s_median": jump_s,
        "jump_limit_s": JUMP_LIMIT_S,
        "jump_vs_limit": jump_s / JUMP_LIMIT_S,
        "jump_trials": trials,
        "jump_successes": wins,
        "jump_wilson_low": low,
        "jump_wilson_high": high,
    }
