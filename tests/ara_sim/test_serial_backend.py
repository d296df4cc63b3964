"""The serial twin as a `Backend`: same outcomes as in-process, deterministic, safe on bad input."""

from __future__ import annotations

import os

import numpy as np
import pytest

from ara_sim.backends import make_backend
from ara_sim.batch import run_trial, trial_seed
from ara_sim.firmware_twin import WireFaults
from ara_sim.scenarios import RunOptions, all_scenarios
from ara_sim.serial_backend import SerialTwinBackend
from ara_sim.sim_backend import SimConfig
from controllers.hardware import Backend, Command, CommandError, MagnetMode
from scenes.fixtures import build_fixture

# scenarios whose serial and in-process outcomes must agree (issue 6); those not registered yet
# are skipped by name
EQUIVALENT = ("drive-wall", "jump-perpendicular", "inspect-k")
COVERAGE_TOL = 0.01


def _registered(name: str) -> None:
    if name not in all_scenarios():
        pytest.skip(f"scenario {name!r} is not registered yet")


def assert_same_outcome(sim: dict, serial: dict) -> None:
    assert serial["success"] == sim["success"]
    assert serial["falls"] == sim["falls"]
    assert serial["safety_violations"] == sim["safety_violations"]
    if sim.get("coverage") is None or serial.get("coverage") is None:
        assert serial.get("coverage") == sim.get("coverage")
    else:
        assert abs(serial["coverage"] - sim["coverage"]) <= COVERAGE_TOL
    for key in ("outcome", "jumps_succeeded"):
        assert serial.get(key) == sim.get(key)
    if "distance_m" in sim:
        assert abs(serial["distance_m"] - sim["distance_m"]) <= 0.005


@pytest.mark.slow
@pytest.mark.parametrize("name", EQUIVALENT)
def test_serial_gives_the_in_process_outcome(name):
    _registered(name)
    scenario = all_scenarios()[name]
    sim = scenario.run(RunOptions(seed=0, backend="sim"))
    serial = scenario.run(RunOptions(seed=0, backend="serial"))
    assert_same_outcome(sim, serial)


# the 20-trial batch: `ara-sim batch jump-random --trials 20 [--backend serial]`, trial by
# trial (ARA_EQUIV_TRIALS=20; CI runs the first few, within its time budget)
TRIALS = int(os.environ.get("ARA_EQUIV_TRIALS", "2"))


@pytest.mark.slow
@pytest.mark.parametrize("index", range(TRIALS))
def test_jump_random_batch_trials_are_the_same_over_serial(index):
    _registered("jump-random")
    seed = trial_seed(0, index)
    sim = run_trial("jump-random", index, seed, backend="sim")
    serial = run_trial("jump-random", index, seed, backend="serial")
    assert "error" not in sim and "error" not in serial, (sim.get("error"), serial.get("error"))
    assert_same_outcome(sim, serial)


def _short_drive(backend, ticks: int = 60) -> np.ndarray:
    backend.activate()
    obs = backend.read()
    for _ in range(ticks):
        speed = 2.0 if obs.time_s < 0.6 else 0.0
        backend.write(Command((speed,) * 4, None, (MagnetMode.UNTOUCHED,) * 2))
        obs = backend.read()
    state = backend.twin.robot_state()
    backend.deactivate()
    backend.close()
    return state


def test_serial_backend_is_a_backend_and_deterministic():
    spec = build_fixture("wall", 0)
    a = make_backend("serial", spec, SimConfig(seed=0))
    assert isinstance(a, Backend)
    b = make_backend("serial", spec, SimConfig(seed=0))
    assert np.array_equal(_short_drive(a), _short_drive(b))


def test_serial_observation_matches_the_physics():
    backend = SerialTwinBackend(build_fixture("wall", 0), SimConfig(seed=0, gap_noise_m=0.0))
    backend.configure()
    try:
        backend.activate()
        q = (0.05, 0.1, -0.05, 0.0, 0.1, 0.0)
        for _ in range(20):
            backend.write(Command((0.0,) * 4, q, (MagnetMode.UNTOUCHED,) * 2))
        obs = backend.read()
        tw = backend.twin
        truth_q = tw.data.qpos[tw.joint_qadr]
        np.testing.assert_allclose(obs.joint_pos_rad, truth_q, atol=1e-5)  # 1,003,846 pulses/rev
        assert obs.time_s == pytest.approx(tw.time_s)
        assert obs.link_ok and not obs.faults
        for k, foot in enumerate(obs.feet):
            assert foot.gap_m == pytest.approx(tw.measured_gap(k), abs=1e-6)  # binary32
            assert foot.magnet_mode is MagnetMode.UNTOUCHED
            assert foot.gap_m == pytest.approx(0.001, abs=5e-5)  # the gap PID holds 1 mm
    finally:
        backend.close()


def test_out_of_range_commands_never_reach_the_wire():
    backend = SerialTwinBackend(build_fixture("wall", 0), SimConfig(seed=0))
    backend.configure()
    try:
        backend.activate()
        sent = len(backend.host.link.sent)
        with pytest.raises(CommandError, match="joint2"):
            backend.write(Command(joint_target_rad=(0.0, 2.5, 0.0, 0.0, 0.0, 0.0)))
        with pytest.raises(CommandError, match="wheel"):
            backend.write(Command(wheel_speed_rad_s=(20.0, 0.0, 0.0, 0.0)))
        assert len(backend.host.link.sent) == sent and not backend.firmware.acted
    finally:
        backend.close()


@pytest.mark.parametrize("kind", ["sim", "serial"])
def test_no_backend_releases_both_arrays(kind):
    """The low level's interlock, in process and over the wire: refused, nothing applied."""
    backend = make_backend(kind, build_fixture("wall", 0), SimConfig(seed=0))
    try:
        backend.activate()
        before = list(backend.twin.modes)
        both = (MagnetMode.RELEASED, MagnetMode.RELEASED)
        with pytest.raises(CommandError, match="both arrays"):
            backend.write(Command(magnet_modes=both))
        assert list(backend.twin.modes) == before and backend.safety.total_violations == 0
        if kind == "serial":
            assert not backend.firmware.acted
    finally:
        backend.deactivate()
        backend.close()


def test_the_monitor_judges_what_the_firmware_applied():
    """A link loss: the host holds the robot whatever the controller asks, so the wheels the
    controller requests while an array is touched never reach the firmware: no violation. The
    same requests in process are applied, and counted."""

    def run(kind):
        backend = make_backend(kind, build_fixture("wall", 0), SimConfig(seed=0))
        try:
            backend.activate()
            touched = (MagnetMode.TOUCHED, MagnetMode.UNTOUCHED)
            if kind == "serial":
                backend.firmware.faults = WireFaults(quiet=((0.0, 10.0),))  # no telemetry: lost
            for tick in range(30):  # 200 ms of nothing, then wheels while touched
                backend.read()
                if tick < 10:
                    backend.write(Command())
                else:
                    backend.write(Command(wheel_speed_rad_s=(1.0,) * 4, magnet_modes=touched))
            if kind == "serial":
                assert not backend.read().link_ok  # the hold was the host's, not a quiet link
            return dict(backend.safety.violations)
        finally:
            backend.deactivate()
            backend.close()

    assert run("sim").get("wheels_moving_outside_mobile", 0) > 0
    assert run("serial").get("wheels_moving_outside_mobile", 0) == 0
