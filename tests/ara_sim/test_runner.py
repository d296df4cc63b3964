"""The control loop: a controller that does not look at depth frames is not sent any, and the
run is the same run as one that is sent every frame (sim and serial twin)."""

from __future__ import annotations

import numpy as np
import pytest

from ara_sim.backends import make_backend
from ara_sim.runner import run_loop
from ara_sim.sim_backend import SimConfig
from controllers.hardware import Command, MagnetMode
from controllers.safety import Guarded
from scenes.fixtures import build_fixture

U = MagnetMode.UNTOUCHED


class _Drive:
    """Drives straight for 1 s, then stops; counts the depth frames it was given.

    It never lets a frame change what it commands, so its commands (and the physics) cannot
    depend on which frames arrive. `blind_after_s`: from then on it says it wants none."""

    def __init__(self, blind_after_s: float | None):
        self.blind_after_s = blind_after_s
        self.frames: list[float] = []
        self.time_s = 0.0

    @property
    def wants_depth(self) -> bool:
        return self.blind_after_s is None or self.time_s < self.blind_after_s

    @property
    def done(self) -> bool:
        return self.time_s >= 1.5

    def update(self, obs):
        self.time_s = obs.time_s
        if obs.depth is not None:
            self.frames.append(obs.depth.stamp_s)
        speed = 3.0 if obs.time_s < 1.0 else 0.0
        return Command((speed,) * 4, None, (U, U))


def _run(kind: str, blind_after_s: float | None):
    config = SimConfig(camera=True, camera_rate_hz=10.0, seed=3)
    backend = make_backend(kind, build_fixture("wall", 0), config)
    controller = _Drive(blind_after_s)
    backend.activate()
    try:
        run_loop(backend, Guarded(controller), max_time_s=5.0)
        state = backend.twin.robot_state()
    finally:
        backend.deactivate()
        backend.close()
    return controller.frames, state


@pytest.mark.parametrize("kind", ["sim", "serial"])
def test_frames_go_only_to_a_controller_that_wants_them(kind):
    seeing, state_seeing = _run(kind, None)
    blind, state_blind = _run(kind, 0.5)
    # 10 Hz until the tick at 1.5 s that ends the run: frames at 0, 0.1, ..., 1.5
    np.testing.assert_allclose(seeing, np.arange(16) * 0.1, atol=1e-9)
    assert blind == [t for t in seeing if t <= 0.5 + 0.02 + 1e-9]  # up to the tick it said so
    assert len(blind) < len(seeing)
    np.testing.assert_array_equal(state_blind, state_seeing)  # the same run, bit for bit


@pytest.mark.slow
@pytest.mark.parametrize("name, seed", [("drive-wall", 0), ("jump-perpendicular", 3)])
def test_a_recorded_run_is_the_same_run(tmp_path, name, seed):
    from ara_sim.batch import comparable
    from ara_sim.scenarios import RESULT_KEYS, RunOptions, get

    scenario = get(name)
    plain = scenario.run(RunOptions(seed=seed))
    assert set(RESULT_KEYS) <= set(plain), set(RESULT_KEYS) - set(plain)  # issue 5's keys
    recorded = scenario.run(RunOptions(seed=seed, record=str(tmp_path / "run.rrd")))
    assert (tmp_path / "run.rrd").stat().st_size > 0
    recorded.pop("record", None), plain.pop("record", None)
    assert comparable(recorded) == comparable(plain)  # every figure, to the last bit
