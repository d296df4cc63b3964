"""The link's framing and messages against the third-party `cobs` and `crc` packages."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from cobs import cobs
from crc import Calculator, Crc16
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import link_fuzz
from controllers.hardware import CommandError, MagnetMode
from controllers.link_arduino import ArduinoLink, LinkConfig
from controllers.serial_framing import (
    FrameDecoder,
    Reject,
    cobs_decode,
    cobs_encode,
    crc16,
    encode_frame,
)
from controllers.serial_messages import (
    ARDUINO_TO_HOST,
    HOST_TO_ARDUINO,
    Fault,
    MsgType,
    Telemetry,
    WheelCommand,
)

CODES = {"touched": 0, "untouched": 1, "released": 2}  # docs/protocol.md
CCITT_FALSE = Calculator(Crc16.IBM_3740, optimized=True)


def test_crc_is_ccitt_false_with_its_check_value():
    assert crc16(b"123456789") == 0x29B1 == CCITT_FALSE.checksum(b"123456789")


@settings(max_examples=300, derandomize=True)
@given(st.binary(max_size=300))
def test_crc_agrees_with_crc_package(data):
    assert crc16(data) == CCITT_FALSE.checksum(data)


@settings(max_examples=300, derandomize=True)
@given(st.binary(max_size=600))
def test_cobs_agrees_with_cobs_package(data):
    encoded = cobs_encode(data)
    assert encoded == cobs.encode(data)
    assert b"\x00" not in encoded
    assert cobs_decode(encoded) == data == cobs.decode(encoded)


def _loop_link() -> ArduinoLink:
    link = ArduinoLink(LinkConfig(url="loop://"), clock=lambda: 0.0)
    link.transport.open()
    return link


def test_link_frames_decode_with_independent_packages():
    link = _loop_link()
    sent = [
        ((1.5, -2.25, 0.125, 11.0), (MagnetMode.UNTOUCHED, MagnetMode.TOUCHED)),
        ((0.0, 0.0, 0.0, 0.0), (MagnetMode.RELEASED, MagnetMode.TOUCHED)),
    ]
    for speeds, modes in sent:
        link.send_command(WheelCommand(speeds, modes))
    wire = link.transport.port.read(1000)
    link.close()
    frames = wire.split(b"\x00")[:-1]
    assert len(frames) == 2
    for k, (encoded, (speeds, modes)) in enumerate(zip(frames, sent, strict=True)):
        raw = cobs.decode(encoded)
        assert CCITT_FALSE.checksum(raw[:-2]) == int.from_bytes(raw[-2:], "big")
        assert raw[0] == MsgType.COMMAND and raw[1] == k
        *wheels, front, rear, flags = struct.unpack("<4f2BB", raw[2:-2])
        assert wheels == list(speeds)  # exactly representable in binary32
        assert (front, rear) == (CODES[modes[0].value], CODES[modes[1].value])
        assert flags == 0


def test_out_of_range_commands_are_never_encoded():
    for speeds in [(12.5, 0, 0, 0), (float("nan"), 0, 0, 0), (0, 0, 0)]:
        with pytest.raises(CommandError):
            WheelCommand(speeds, (MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED)).pack()


def test_telemetry_round_trips_in_binary32():
    rng = np.random.default_rng(3)
    v = rng.normal(size=30).astype(np.float32).astype(float)
    t = Telemetry(
        123456,
        7,
        tuple(v[0:4]),
        tuple(v[4:8]),
        (0.001, float("nan")),
        (3.0, 0.0),
        (MagnetMode.TOUCHED, MagnetMode.RELEASED),
        Fault.WATCHDOG | Fault.GAP_SENSOR,
        tuple(v[8:16]),
        tuple(v[16:22]),
        tuple(v[22:28]),
    )
    back = Telemetry.unpack(t.pack())
    assert back.wheel_angle_rad == t.wheel_angle_rad
    assert back.imu_accel_m_s2 == t.imu_accel_m_s2
    assert back.gap_m[0] == pytest.approx(0.001, rel=1e-7) and np.isnan(back.gap_m[1])
    assert back.magnet_modes == t.magnet_modes and back.faults == t.faults
    assert len(t.pack()) == ARDUINO_TO_HOST[MsgType.TELEMETRY]


def test_every_bad_frame_is_rejected_and_counted_by_reason():
    body = bytes(HOST_TO_ARDUINO[MsgType.HEARTBEAT])
    good = encode_frame(MsgType.HEARTBEAT, 10, body)
    raw = bytes((MsgType.HEARTBEAT, 11)) + body
    bad_crc = cobs.encode(raw + ((crc16(raw) ^ 1).to_bytes(2, "big"))) + b"\x00"
    wrong_len = encode_frame(MsgType.HEARTBEAT, 12, body + b"\x01")
    unknown = encode_frame(0x42, 13, body)
    duplicate = encode_frame(MsgType.HEARTBEAT, 10, body)
    behind = encode_frame(MsgType.HEARTBEAT, 200, body)  # 66 behind 10 (mod 256)
    not_cobs = b"\x05\x01\x00"
    short = cobs.encode(b"\x02\x01") + b"\x00"
    overflow = b"\x07" * 400 + b"\x00"
    ahead = encode_frame(MsgType.HEARTBEAT, 14, body)
    decoder = FrameDecoder(HOST_TO_ARDUINO)
    stream = good + bad_crc + wrong_len + unknown + duplicate + behind + not_cobs + short
    frames = decoder.feed(stream + overflow + ahead)
    assert [(f.msg_type, f.seq) for f in frames] == [
        (MsgType.HEARTBEAT, 10),
        (MsgType.HEARTBEAT, 14),
    ]
    assert decoder.rejected == {
        Reject.CRC: 1,
        Reject.LENGTH: 2,
        Reject.TYPE: 1,
        Reject.SEQUENCE: 2,
        Reject.COBS: 1,
        Reject.OVERFLOW: 1,
    }
    assert decoder.lost == 3  # 11, 12, 13 never arrived as valid frames


def test_decoder_resumes_mid_stream_and_across_chunks():
    frames = [encode_frame(MsgType.HEARTBEAT, k, bytes((k, 0, 0, 1))) for k in range(5)]
    stream = frames[0][7:] + b"".join(frames[1:])  # joined in the middle of frame 0
    decoder = FrameDecoder(HOST_TO_ARDUINO)
    got = [f for i in range(0, len(stream), 3) for f in decoder.feed(stream[i : i + 3])]
    assert [f.seq for f in got] == [1, 2, 3, 4]
    assert decoder.bad_frames == 1


def test_python_decoder_fuzz_ci():
    """Fuzz (few examples in CI; `ara-sim bench link` runs >= 100,000)."""
    stats = link_fuzz.run(400, cpp=None, seed=1)
    assert stats["examples"] == 400 and stats["frames_accepted"] > 0
