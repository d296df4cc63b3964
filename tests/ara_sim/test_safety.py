"""The twin's safety monitor: its per-tick computations against plain numpy ones on random input.

The monitor judges contacts, joint targets and the root's speed with plain Python floats (a
handful of values a tick); here each is checked against the numpy formulation it replaced, on
random geoms, contact sets, targets and velocities, and its verdicts on a real twin.
"""

import math

import mujoco
import numpy as np

from ara_sim.safety import SafetyMonitor
from ara_sim.twin import Twin
from controllers.hardware import Command, MagnetMode
from scenes.catalog import build_scene

U, T, R = MagnetMode.UNTOUCHED, MagnetMode.TOUCHED, MagnetMode.RELEASED


def _monitor(seed: int = 0) -> SafetyMonitor:
    return SafetyMonitor(Twin(build_scene("random-jump", seed)))


def _numpy_contacts(mon: SafetyMonitor, g1, g2, efc):
    """The contact verdicts as whole-array numpy operations."""
    g1, g2, active = np.asarray(g1), np.asarray(g2), np.asarray(efc) >= 0
    wheel, steel, robot = mon.wheel_geom, mon.steel_geom, mon.robot_geom
    other = np.where(wheel[g1], g2, np.where(wheel[g2], g1, -1))
    touching = active & (other >= 0)
    off_steel = bool(np.any(touching & ~steel[np.maximum(other, 0)]))
    on_steel = bool(np.any(active & ((robot[g1] & steel[g2]) | (robot[g2] & steel[g1]))))
    return off_steel, on_steel


def test_contact_verdicts_match_numpy_on_random_contact_sets():
    mon = _monitor()
    ngeom = len(mon.robot_geom)
    wheels = np.flatnonzero(mon.wheel_geom)
    steel = np.flatnonzero(mon.steel_geom)
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(3000):
        n = int(rng.integers(0, 12))
        # biased towards wheels and steel so every verdict occurs
        pool = np.concatenate([wheels, steel, rng.integers(0, ngeom, 6)])
        g1 = rng.choice(pool, n).tolist()
        g2 = rng.choice(pool, n).tolist()
        efc = rng.integers(-2, 5, n).tolist()
        expected = _numpy_contacts(mon, g1, g2, efc) if n else (False, False)
        assert mon.contacts(g1, g2, efc) == expected
        seen.add(expected)
    assert seen == {(a, b) for a in (False, True) for b in (False, True)}


def test_root_speed_is_numpys_norm_bit_for_bit():
    rng = np.random.default_rng(6)
    for _ in range(2000):
        v = rng.normal(0.0, 10.0 ** rng.uniform(-6, 2), 3)
        assert math.sqrt(v.dot(v)) == float(np.linalg.norm(v))


def test_joint_target_limits_match_numpy_on_random_targets():
    mon = _monitor()
    lo, hi = mon.twin.joint_range[:, 0], mon.twin.joint_range[:, 1]
    rng = np.random.default_rng(7)
    flagged = 0
    for i in range(2000):
        q = rng.uniform(lo - 0.01, hi + 0.01)
        if i % 5 == 0:  # right at a bound give or take the tolerance
            k = int(rng.integers(0, 6))
            q[k] = (lo if rng.random() < 0.5 else hi)[k] + rng.choice([-1e-3, 1e-3, 0.0])
        expected = bool(np.any(q < lo - 1e-3) or np.any(q > hi + 1e-3))
        before = mon.violations["joint_target_out_of_limits"]
        mon.check(Command(joint_target_rad=tuple(q), magnet_modes=(U, U)))
        assert (mon.violations["joint_target_out_of_limits"] > before) == expected
        flagged += expected
    assert 0 < flagged < 2000


def test_command_invariants_are_flagged():
    mon = _monitor()
    mon.check(Command(magnet_modes=(T, U)))
    assert mon.total_violations == 0
    mon.check(Command(wheel_speed_rad_s=(1.0, 0.0, 0.0, 0.0), magnet_modes=(T, U)))
    assert mon.violations["wheels_moving_outside_mobile"] == 1
    mon.check(Command(magnet_modes=(R, R)))
    assert mon.violations["both_released"] == 1
    mon.check(Command(magnet_modes=(T, R)))  # a handover: the other array touched
    assert mon.violations["released_unsupported"] == 0
    for modes in ((R, U), (U, R)):  # a released foot hanging on an array in hover mode
        mon.check(Command(magnet_modes=modes))
    assert mon.violations["released_unsupported"] == 2 and mon.violations["both_released"] == 1


def test_a_robot_on_its_wheels_is_attached_and_a_dropped_one_falls():
    mon = _monitor(1)
    tw = mon.twin
    for _ in range(20):
        tw.step(5)
        mon.check(Command())
    assert mon.falls == 0 and mon.total_violations == 0
    # lift the robot 0.5 m off the steel and drop it: detached, then a fall
    tw.data.qpos[tw.free_qadr + 2] += 0.5
    mujoco.mj_forward(tw.model, tw.data)
    for _ in range(20):
        tw.step(5)
        mon.check(Command())
    assert mon.falls == 1
    assert any(e.kind == "fall" for e in mon.events)


def test_a_lift_through_its_stop_is_flagged_once_per_episode_and_full_travel_is_not():
    mon = _monitor(2)
    tw = mon.twin
    # every mode on each foot in turn, the other touched: the lifts run their whole travel
    for k in (0, 1):
        for mode in (T, R, T, U):
            modes = [T, T]
            modes[k] = mode
            tw.set_magnet_modes(tuple(modes))
            for _ in range(40):
                tw.step(5)
                mon.check(Command(magnet_modes=tuple(modes)))
    lo, hi = tw.lift_range
    travelled = tw.data.qpos[tw.lift_qadr]
    assert mon.violations["physics_blowthrough"] == 0, mon.events
    assert all(lo - 1e-3 <= z <= hi + 1e-3 for z in travelled)
    # the array forced 86 mm past its lower stop (what a solver kick did at a bar junction)
    a = int(tw.lift_qadr[1])
    for z in (lo - 0.086, lo - 0.05, hi, lo - 0.012, hi + 0.007):
        tw.data.qpos[a] = z
        mon.check(Command(magnet_modes=(T, T)))
    # out, still out (one episode), back in, out again (a second), then pressed 7 mm past
    # the upper stop (a foot on bare ground): within the tolerance
    assert mon.violations["physics_blowthrough"] == 2
    assert [e.detail for e in mon.events if e.kind == "physics_blowthrough"][0].startswith(
        "rear lift at -88"
    )
