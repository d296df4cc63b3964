"""Bad input on the robot's ports: `python -m controllers.serial_check` prints one line, exits 2."""

from __future__ import annotations

import subprocess
import sys
import threading

import pytest
import serial

from ara_sim.dynamixel_twin import DynamixelTwin
from ara_sim.firmware_twin import FirmwareTwin
from ara_sim.twin import Twin
from scenes.fixtures import build_fixture

robot_servos: list = []  # the servo twin behind the `robot` fixture


@pytest.fixture(scope="module")
def robot():
    """A firmware twin answering start-up heartbeats in a thread, and the servo twin."""
    twin = Twin(build_fixture("wall", 0))
    servos = DynamixelTwin(twin.data.qpos[twin.joint_qadr].copy())
    firmware = FirmwareTwin(twin, servos, steps_per_period=5)
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            firmware.serve_idle(0.02)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    robot_servos[:] = [servos]
    yield firmware.path, servos.path
    stop.set()
    thread.join()
    firmware.close()
    servos.close()


def check(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "controllers.serial_check", "--connect-timeout", "0.5", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


def one_line_error(done: subprocess.CompletedProcess, pattern: str) -> None:
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and pattern in lines[0] and "Traceback" not in done.stderr
    assert done.stdout == ""


def test_healthy_robot(robot):
    arduino, dxl = robot
    done = check("--arduino", arduino, "--dynamixel", dxl)
    assert done.returncode == 0 and done.stdout.startswith("link ok"), done.stderr


def test_port_that_does_not_exist(robot):
    one_line_error(
        check("--arduino", "/dev/ttyACM_NOPE", "--dynamixel", robot[1]), "does not exist"
    )


def test_busy_port(robot):
    arduino, dxl = robot
    holder = serial.serial_for_url(arduino, baudrate=1_000_000, exclusive=True)
    try:
        one_line_error(check("--arduino", arduino, "--dynamixel", dxl), "busy")
    finally:
        holder.close()


def test_wrong_baud_rate(robot):
    arduino, dxl = robot
    one_line_error(check("--arduino", arduino, "--dynamixel", dxl, "--baud", "115200"), "baud")
    one_line_error(check("--arduino", arduino, "--baud", "12345"), "baud rate 12345")


def test_robot_backend_powers_an_unpowered_arm_where_it_stands(robot):
    """The real-robot lifecycle: goals = present positions, then torque on, then hold."""
    from ara_sim.dynamixel_twin import ADDR_GOAL_POSITION, ADDR_TORQUE_ENABLE, _s32
    from controllers.link_arduino import LinkConfig
    from controllers.serial_robot import RobotBackend, RobotConfig

    arduino, dxl = robot
    backend = RobotBackend(RobotConfig(link=LinkConfig(url=arduino), dynamixel_url=dxl))
    try:
        backend.configure()
        before, _ = backend.bus.read_state()
        backend.activate()
        assert backend.bus.torque_enabled() == (True,) * 6
        servos = robot_servos[0]
        goals = [
            _s32(servos.table[i][ADDR_GOAL_POSITION : ADDR_GOAL_POSITION + 4]) for i in range(1, 7)
        ]
        assert all(servos.table[i][ADDR_TORQUE_ENABLE] == 1 for i in range(1, 7))
        assert goals == [round(q / (2 * 3.141592653589793) * 1_003_846) for q in before]
    finally:
        backend.close()
