"""`ara-sim bench jump`: the jump success rate over seeded `jump-random` trials, with its interval.

200 trials (20 with `--quick`) through `ara-sim batch`'s machinery (seeds from
`SeedSequence(0)`, one worker per core), against the issue's target: a Wilson 95 % lower bound
of at least 0.95, no fall, every infeasible target refused. The batch's wall time, scaled to
1,000 trials, is issue 7's figure (target 10 min on this machine): a projection from 200 real
trials of the real mix, not from a few.
"""

from __future__ import annotations

from ara_sim.batch import BatchConfig, run_batch

TARGET_WILSON_LOW = 0.95
TARGET_1000_MIN = 10.0


def run(quick: bool = False) -> dict:
    trials = 20 if quick else 200
    summary, results = run_batch(BatchConfig("jump-random", trials))
    infeasible = [t for t in results if t.get("feasible") is False]
    feasible = [t for t in results if t.get("feasible") is True]
    walls = sorted(t["wall_time_s"] for t in results if "wall_time_s" in t)
    return {
        "scenario": "jump-random",
        "trials": summary["trials"],
        "successes": summary["successes"],
        "success_rate": summary["success_rate"],
        "wilson_low": summary["wilson_low"],
        "wilson_high": summary["wilson_high"],
        "target_wilson_low": TARGET_WILSON_LOW,
        "falls": summary["falls"],
        "refused": summary["refused"],
        "feasible_trials": len(feasible),
        "feasible_successes": sum(t["success"] for t in feasible),
        "infeasible_trials": len(infeasible),
        "infeasible_refused": sum(t["success"] for t in infeasible),
        "trial_wall_s_median": walls[len(walls) // 2] if walls else None,
        "trial_wall_s_mean": sum(walls) / len(walls) if walls else None,
        "workers": summary["workers"],
        "batch_wall_s": summary["wall_time_s"],
        "projected_1000_trials_min": summary["wall_time_s"] * 1000 / summary["trials"] / 60,
        "target_1000_trials_min": TARGET_1000_MIN,
        "failure_reasons": summary["failure_reasons"],
    }
