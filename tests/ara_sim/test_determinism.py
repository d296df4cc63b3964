"""Same seed, same run: the drive-wall trajectory is bit-identical within one machine."""

import hashlib

import numpy as np

from ara_sim.runner import run_loop
from ara_sim.sim_backend import SimBackend, SimConfig
from controllers.drive import DriveConfig, DriveStraight
from scenes.fixtures import build_fixture


def trajectory_digest(seed: int) -> tuple[str, np.ndarray]:
    backend = SimBackend(build_fixture("wall", seed), SimConfig(seed=seed))
    backend.configure()
    backend.activate()
    digest = hashlib.sha256()

    class Tap:
        """Forward to the controller and hash the full physical state every tick."""

        def __init__(self, inner):
            self.inner = inner

        def update(self, obs):
            digest.update(backend.twin.robot_state().tobytes())
            digest.update(np.asarray(obs.feet[0].gap_m).tobytes())
            return self.inner.update(obs)

        @property
        def done(self):
            return self.inner.done

    run_loop(backend, Tap(DriveStraight(DriveConfig(distance_m=0.2, hold_s=1.0))), max_time_s=10)
    return digest.hexdigest(), backend.twin.robot_state()


def test_same_seed_gives_identical_trajectory():
    a, state_a = trajectory_digest(3)
    b, state_b = trajectory_digest(3)
    assert a == b
    assert np.array_equal(state_a, state_b)


def test_other_seed_gives_another_trajectory():
    # the seed moves the sensor noise (and the fixture's plate thickness): the run differs
    assert trajectory_digest(3)[0] != trajectory_digest(4)[0]
