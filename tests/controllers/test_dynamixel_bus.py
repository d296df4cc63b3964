"""The Dynamixel bus and its twin, driven by the unmodified official ROBOTIS SDK."""

from __future__ import annotations

import math

import dynamixel_sdk as sdk
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ara_sim.dynamixel_twin import (
    ERR_ACCESS,
    ERR_CRC,
    ERR_INSTRUCTION,
    MODELS,
    DynamixelTwin,
    dxl_crc,
)
from controllers.dynamixel_bus import (
    ADDR_GOAL_POSITION,
    ADDR_PRESENT_POSITION,
    ADDR_TORQUE_ENABLE,
    DynamixelBus,
    pulse_to_rad,
)
from controllers.hardware import BackendError

Q0 = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6])


@pytest.fixture
def servos():
    twin = DynamixelTwin(Q0)
    yield twin
    twin.close()


@pytest.fixture
def port(servos):
    handler = sdk.PortHandler(servos.path)
    assert handler.openPort()
    yield handler
    handler.closePort()


@settings(max_examples=200, derandomize=True)
@given(st.binary(max_size=200))
def test_twin_crc_is_the_sdk_crc(data):
    assert dxl_crc(data) == sdk.PacketHandler(2.0).updateCRC(0, list(data), len(data))


def test_sdk_pings_every_servo(servos, port):
    ph = sdk.PacketHandler(2.0)
    for dxl_id in range(1, 7):
        model, result, error = ph.ping(port, dxl_id)
        assert (model, result, error) == (MODELS[dxl_id], sdk.COMM_SUCCESS, 0)
    assert MODELS[2] == MODELS[5] == 2020 and MODELS[1] == 2010  # PH54-200 pitch, PH54-100 yaw
    found, result = ph.broadcastPing(port)
    assert result == sdk.COMM_SUCCESS and sorted(found) == [1, 2, 3, 4, 5, 6]
    _, result, _ = ph.ping(port, 7)  # no such servo: the SDK times out
    assert result == sdk.COMM_RX_TIMEOUT


def test_sdk_reads_and_writes_the_control_table(servos, port):
    ph = sdk.PacketHandler(2.0)
    present, result, error = ph.read4ByteTxRx(port, 3, ADDR_PRESENT_POSITION)
    assert result == sdk.COMM_SUCCESS and error == 0
    assert present == round(0.3 / (2 * math.pi) * 1_003_846)  # e-manual: 1,003,846 pulses/rev
    assert pulse_to_rad(present) == pytest.approx(0.3, abs=1e-5)
    # FF FF FD inside the data forces byte stuffing both ways
    result, error = ph.write4ByteTxRx(port, 2, ADDR_GOAL_POSITION, 0x00FDFFFF)
    assert (result, error) == (sdk.COMM_SUCCESS, 0)
    value, result, error = ph.read4ByteTxRx(port, 2, ADDR_GOAL_POSITION)
    assert (value, result, error) == (0x00FDFFFF, sdk.COMM_SUCCESS, 0)
    result, error = ph.write1ByteTxRx(port, 1, ADDR_TORQUE_ENABLE, 1)
    assert (result, error) == (sdk.COMM_SUCCESS, 0)
    assert servos.table[1][ADDR_TORQUE_ENABLE] == 1
    result, error = ph.write4ByteTxRx(port, 1, ADDR_PRESENT_POSITION, 5)  # read-only
    assert result == sdk.COMM_SUCCESS and error == ERR_ACCESS


def test_twin_answers_bad_packets_with_error_status(servos, port):
    ph = sdk.PacketHandler(2.0)
    packet = [0xFF, 0xFF, 0xFD, 0x00, 4, 3, 0, 0x01, 0, 0]  # PING to ID 4
    crc = dxl_crc(bytes(packet[:-2]))
    packet[-2:] = [crc & 0xFF, crc >> 8 ^ 0x01]  # corrupt the CRC
    for raw, expected in ((packet, ERR_CRC), ([0xFF, 0xFF, 0xFD, 0x00, 4, 3, 0, 0x77], None)):
        if expected is None:  # an unknown instruction, with a good CRC
            c = dxl_crc(bytes(raw))
            raw = raw + [c & 0xFF, c >> 8]
            expected = ERR_INSTRUCTION
        port.writePort(raw)
        port.setPacketTimeout(11)
        status, result = ph.rxPacket(port, False)
        assert result == sdk.COMM_SUCCESS
        assert status[sdk.PKT_ID] == 4 and status[sdk.PKT_ERROR] == expected


def test_bus_moves_servos_at_the_profile_velocity(servos):
    bus = DynamixelBus(servos.path)
    bus.open()
    try:
        bus.set_profile_velocity(0.5)
        bus.set_torque(True)
        bus.write_goals(tuple(Q0 + 1.0))
        dt = 0.004
        for _ in range(250):  # 1 s
            setpoint = servos.step(dt)
        # e-manual unit 0.01 rev/min; 0.5 rad/s rounds to 477 units
        speed = 477 * 0.01 * 2 * math.pi / 60
        np.testing.assert_allclose(setpoint - Q0, speed * 1.0, atol=1e-3)
        servos.publish(setpoint, np.full(6, speed))
        pos, vel = bus.read_state()
        np.testing.assert_allclose(pos, setpoint, atol=1e-5)
        np.testing.assert_allclose(vel, speed, atol=0.01 * 2 * math.pi / 60)
    finally:
        bus.close()


def test_bus_reports_missing_and_busy_ports(servos):
    with pytest.raises(BackendError, match="does not exist"):
        DynamixelBus("/dev/ttyDXL_NOPE").open()
    first = DynamixelBus(servos.path)
    first.open()
    try:
        with pytest.raises(BackendError, match="busy"):
            DynamixelBus(servos.path).open()
    finally:
        first.close()
    with pytest.raises(BackendError, match="not a Dynamixel rate"):
        DynamixelBus(servos.path, baud=12345).open()


def test_sdk_sync_write_reaches_every_servo(servos, port):
    ph = sdk.PacketHandler(2.0)
    group = sdk.GroupSyncWrite(port, ph, ADDR_GOAL_POSITION, 4)
    for dxl_id in range(1, 7):
        group.addParam(dxl_id, list((1000 + dxl_id).to_bytes(4, "little")))
    assert group.txPacket() == sdk.COMM_SUCCESS  # no status packets for a sync write
    for dxl_id in range(1, 7):  # each read is answered after the write was applied
        value, result, error = ph.read4ByteTxRx(port, dxl_id, ADDR_GOAL_POSITION)
        assert (value, result, error) == (1000 + dxl_id, sdk.COMM_SUCCESS, 0)
