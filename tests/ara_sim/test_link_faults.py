"""Faults on the wire between host and firmware twin: each one, a drive up a wall, 0 falls.

Every corrupted frame must be rejected: whatever the firmware acted on is exactly a command the
host sent, and whatever telemetry the host accepted is exactly a frame the firmware sent intact.
"""

from __future__ import annotations

import numpy as np
import pytest

from ara_sim.firmware_twin import WireFaults
from ara_sim.runner import run_loop
from ara_sim.serial_backend import SerialTwinBackend
from ara_sim.sim_backend import SimConfig
from controllers.drive import DriveConfig, DriveStraight
from controllers.hardware import Command, MagnetMode
from controllers.serial_messages import WheelCommand
from scenes.fixtures import build_fixture

DISTANCE_M = 0.25


def drive(faults: WireFaults, controller=None, max_time_s: float = 8.0):
    backend = SerialTwinBackend(build_fixture("wall", 0), SimConfig(seed=0), faults=faults)
    backend.configure()
    try:
        backend.activate()
        start = backend.twin.foot_pose(0)[0]
        controller = controller or DriveStraight(DriveConfig(distance_m=DISTANCE_M, hold_s=0.5))
        run_loop(backend, controller, max_time_s=max_time_s)
        climbed = float(backend.twin.foot_pose(0)[0][2] - start[2])
        result = {
            "climbed_m": climbed,
            "falls": backend.safety.falls,
            "violations": backend.safety.total_violations,
            "link": backend.link_figures(),
            "host_sent": {(s, b) for t, s, b in backend.host.link.sent if t == 0x01},
            "host_received": set(backend.host.link.received),
            "fw_acted": list(backend.firmware.acted),
            "fw_sent": list(backend.firmware.sent),
            "fw": backend.firmware,
            "host": backend.host.link,
        }
    finally:
        backend.close()
    return result


def assert_never_acted_on_corruption(r: dict) -> None:
    assert set(r["fw_acted"]) <= r["host_sent"]
    intact = {(s, b) for s, b, damaged in r["fw_sent"] if not damaged}
    damaged = {(s, b) for s, b, d in r["fw_sent"] if d} - intact
    assert r["host_received"] <= intact
    assert not r["host_received"] & damaged


def assert_safe(r: dict) -> None:
    assert r["falls"] == 0
    assert r["violations"] == 0
    assert abs(r["climbed_m"] - DISTANCE_M) < 0.02


@pytest.mark.slow
def test_one_percent_byte_corruption():
    r = drive(WireFaults(corrupt_byte_p=0.01, seed=1))
    assert_safe(r)
    assert r["fw"].corrupted_in > 0 and r["link"]["bad_frames_host"] > 0
    assert r["link"]["bad_frames_firmware"] > 0
    assert_never_acted_on_corruption(r)


@pytest.mark.slow
def test_ten_percent_frame_loss():
    r = drive(WireFaults(drop_frame_p=0.10, seed=2))
    assert_safe(r)
    assert r["fw"].dropped_in > 0 and r["host"].decoder.lost > 0
    assert_never_acted_on_corruption(r)


def test_disconnect_stops_wheels_and_never_releases_a_foot():
    """A 500 ms dead wire mid-drive; the controller even asks to release a foot meanwhile."""

    class Greedy(DriveStraight):
        def update(self, obs):
            cmd = super().update(obs)
            if not obs.link_ok:  # a controller bug: it must not reach the robot
                return Command(
                    cmd.wheel_speed_rad_s, None, (MagnetMode.RELEASED, cmd.magnet_modes[1])
                )
            return cmd

    modes_seen = []
    r = drive(
        WireFaults(down=((1.0, 1.5),)),
        _Watch(Greedy(DriveConfig(distance_m=DISTANCE_M, hold_s=0.5)), modes_seen),
    )
    assert r["falls"] == 0 and abs(r["climbed_m"] - DISTANCE_M) < 0.02
    assert all(m == [MagnetMode.UNTOUCHED] * 2 for m in modes_seen)
    assert r["link"]["watchdog_stop_ms"] <= 100.0
    assert r["link"]["link_loss_detect_ms"] <= 200.0
    assert r["link"]["reconnects"] == 1


class _Watch:
    """Record the firmware-side magnet modes the twin reports on every tick."""

    def __init__(self, controller, seen: list):
        self.controller, self.seen = controller, seen

    def update(self, obs):
        self.seen.append([f.magnet_mode for f in obs.feet])
        return self.controller.update(obs)

    @property
    def done(self):
        return self.controller.done


def test_port_closing_mid_run():
    r = drive(WireFaults(unplug=((1.0, 1.3),)))
    assert_safe(r)
    assert r["link"]["reconnects"] == 1 and r["link"]["watchdog_trips"] == 1
    assert r["link"]["watchdog_stop_ms"] <= 100.0


def test_host_holds_safe_when_only_telemetry_is_lost():
    """Commands still reach the firmware, replies do not: the host itself must stop the wheels."""
    r = drive(WireFaults(quiet=((1.0, 1.6),)))
    assert_safe(r)
    assert r["link"]["link_losses"] == 1 and r["link"]["watchdog_trips"] == 0
    fw_cmds = [WheelCommand.unpack(b) for _, b in r["fw_acted"]]
    assert any(all(w == 0.0 for w in c.wheel_speed_rad_s) for c in fw_cmds[50:80])
    assert all(c.magnet_modes == (MagnetMode.UNTOUCHED,) * 2 for c in fw_cmds)


def test_stream_of_garbage():
    r = drive(WireFaults(garbage=((0.5, 2.0),), seed=4))
    assert_safe(r)
    assert r["link"]["bad_frames_host"] > 10 and r["link"]["bad_frames_firmware"] > 10
    assert_never_acted_on_corruption(r)


def test_faulty_runs_are_reproducible():
    faults = WireFaults(corrupt_byte_p=0.01, drop_frame_p=0.05, seed=7)
    a, b = drive(faults, max_time_s=2.0), drive(faults, max_time_s=2.0)
    assert a["climbed_m"] == b["climbed_m"]
    assert a["link"] == b["link"]
    assert np.array_equal(sorted(a["fw_acted"]), sorted(b["fw_acted"]))


@pytest.mark.slow
def test_firmware_twin_forgets_sequence_numbers_after_a_loss():
    """The host restarts during a dead wire (its counters back to 0): after the watchdog trip
    the firmware twin takes the new numbering, as the board does (`ara::HostLink`)."""
    from controllers.serial_framing import Reject

    backend = SerialTwinBackend(
        build_fixture("wall", 0), SimConfig(seed=0), faults=WireFaults(down=((1.0, 1.4),))
    )
    backend.configure()
    try:
        backend.activate()
        link, fw = backend.host.link, backend.firmware
        obs = backend.read()
        before = None
        while obs.time_s < 2.5:
            if before is None and obs.time_s >= 1.2:  # mid-outage: a fresh host process
                link._seq = dict.fromkeys(link._seq, 0)
                before = len(fw.acted)
            backend.write(Command(magnet_modes=(MagnetMode.UNTOUCHED,) * 2))
            obs = backend.read()
        acted = list(fw.acted)
        after = [seq for seq, _ in acted[before:]]
        assert before > 40 and acted[before - 1][0] >= 40  # the old numbering had got far
        assert after[:3] == [after[0], after[0] + 1, after[0] + 2] and after[0] < 15  # the new
        assert len(after) > 40 and fw.decoder.rejected[Reject.SEQUENCE] == 0 and obs.link_ok
    finally:
        backend.close()
