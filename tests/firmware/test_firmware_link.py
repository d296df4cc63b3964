"""The firmware's C++ codec and watchdog (built with g++) against Python and reference packages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cobs import cobs
from crc import Calculator, Crc16
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import link_fuzz
from controllers.hardware import MagnetMode
from controllers.link_arduino import ArduinoLink, LinkConfig
from controllers.link_cpp import CppLink, build
from controllers.serial_framing import FrameDecoder, encode_frame
from controllers.serial_messages import (
    ARDUINO_TO_HOST,
    HOST_TO_ARDUINO,
    MODE_CODE,
    Fault,
    Heartbeat,
    MsgType,
    Telemetry,
    WheelCommand,
)

CCITT_FALSE = Calculator(Crc16.IBM_3740, optimized=True)


@pytest.fixture(scope="module")
def cpp(tmp_path_factory) -> CppLink:
    return CppLink(build(tmp_path_factory.mktemp("firmware")))


@settings(max_examples=200, derandomize=True)
@given(data=st.binary(max_size=600))
def test_cpp_crc_and_cobs_agree_with_reference_packages(cpp, data):
    assert cpp.crc16(data) == CCITT_FALSE.checksum(data)
    encoded = cpp.cobs_encode(data)
    assert encoded == cobs.encode(data)
    assert cpp.cobs_decode(encoded) == data


@settings(max_examples=100, derandomize=True)
@given(
    msg_type=st.sampled_from(list(MsgType)),
    seq=st.integers(0, 255),
    body=st.binary(max_size=200),
)
def test_cpp_and_python_write_identical_frames(cpp, msg_type, seq, body):
    assert cpp.encode_frame(msg_type, seq, body) == encode_frame(msg_type, seq, body)


def test_firmware_decodes_what_the_python_link_sends(cpp):
    link = ArduinoLink(LinkConfig(url="loop://"), clock=lambda: 12.5)
    link.transport.open()
    rng = np.random.default_rng(0)
    modes = list(MagnetMode)
    sent = []
    for _ in range(40):
        speeds = tuple(float(x) for x in rng.uniform(-12, 12, 4).astype(np.float32))
        pair = (modes[rng.integers(3)], modes[rng.integers(3)])
        link.send_command(WheelCommand(speeds, pair))
        sent.append((speeds, pair))
    link._send(MsgType.HEARTBEAT, Heartbeat(12500).pack())
    wire = link.transport.port.read(100_000)
    link.close()
    decoder = cpp.decoder({int(t): n for t, n in HOST_TO_ARDUINO.items()})
    try:
        raws = decoder.feed(wire)
        assert decoder.rejected() == dict.fromkeys(decoder.REASONS, 0)
    finally:
        decoder.close()
    assert len(raws) == 41 and raws[-1][0] == MsgType.HEARTBEAT
    for raw, (speeds, pair) in zip(raws, sent, strict=False):
        assert raw[0] == MsgType.COMMAND
        parsed = cpp.parse_command(raw[2:-2])
        assert parsed == (speeds, (MODE_CODE[pair[0]], MODE_CODE[pair[1]]))


def test_firmware_rejects_out_of_range_commands(cpp):
    good = WheelCommand((1.0, 1.0, 1.0, 1.0), (MagnetMode.UNTOUCHED,) * 2).pack()
    assert cpp.parse_command(good) is not None
    too_fast = bytearray(good)
    too_fast[0:4] = np.float32(12.5).tobytes()
    nan = bytearray(good)
    nan[4:8] = np.float32("nan").tobytes()
    bad_mode = bytearray(good)
    bad_mode[16] = 3
    for body in (too_fast, nan, bad_mode, good[:-1]):
        assert cpp.parse_command(bytes(body)) is None


def test_python_link_decodes_firmware_telemetry(cpp):
    rng = np.random.default_rng(1)
    decoder = FrameDecoder(ARDUINO_TO_HOST)
    for seq in range(30):
        v = [float(rng.integers(0, 2**32)), float(seq)]
        v += list(rng.normal(size=12).astype(np.float32).astype(float))
        v += [float(rng.integers(3)), float(rng.integers(3)), float(rng.integers(8))]
        v += list(rng.normal(size=20).astype(np.float32).astype(float))
        if seq == 5:
            v[10] = math.nan
        (frame,) = decoder.feed(cpp.telemetry_frame(seq, v))
        t = Telemetry.unpack(frame.body)
        assert frame.seq == seq and t.firmware_time_us == int(v[0]) and t.ack_seq == seq
        assert t.wheel_angle_rad == tuple(v[2:6]) and t.wheel_speed_rad_s == tuple(v[6:10])
        assert t.contact_force_n == tuple(v[12:14])
        assert [MODE_CODE[m] for m in t.magnet_modes] == [int(v[14]), int(v[15])]
        assert t.faults == Fault(int(v[16]))
        assert t.imu_quat_wxyz == tuple(v[17:25]) and t.imu_accel_m_s2 == tuple(v[31:37])
        assert math.isnan(t.gap_m[0]) if seq == 5 else t.gap_m[0] == v[10]
    assert decoder.bad_frames == 0


def test_watchdog_times_out_on_a_wrapping_millisecond_clock(cpp):
    dog = cpp.watchdog(40)
    try:
        assert dog.expired(0)  # tripped until the first frame
        start = 2**32 - 20  # millis() wraps 20 ms after this kick
        dog.kick(start)
        assert not dog.expired(start + 40)
        assert dog.expired(start + 41)
        dog.kick(start + 30)
        assert not dog.expired(start + 70) and dog.expired(start + 71)
    finally:
        dog.close()


def test_cpp_decoder_fuzz_ci(cpp):
    """Both decoders against the cobs/crc oracle (CI size; `ara-sim bench link` runs >= 100k)."""
    stats = link_fuzz.run(400, cpp=cpp, seed=2)
    assert stats["examples"] == 400 and stats["frames_accepted"] > 0
