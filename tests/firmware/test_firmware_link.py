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
from controllers.hardware import CommandError, MagnetMode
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
        if pair == (MagnetMode.RELEASED, MagnetMode.RELEASED):
            pair = (MagnetMode.RELEASED, MagnetMode.TOUCHED)  # never sent: see below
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


def test_no_side_of_the_wire_lets_both_arrays_go(cpp):
    """The interlock below the controller: the host will not encode it, and neither the board
    (C++) nor the firmware twin's message parser accepts it."""
    both = (MagnetMode.RELEASED, MagnetMode.RELEASED)
    with pytest.raises(CommandError, match="both"):
        WheelCommand((0.0,) * 4, both).pack()
    raw = WheelCommand((0.0,) * 4, (MagnetMode.RELEASED, MagnetMode.TOUCHED)).pack()
    forged = raw[:16] + bytes((MODE_CODE[MagnetMode.RELEASED],) * 2) + raw[18:]
    with pytest.raises(ValueError, match="both"):
        WheelCommand.unpack(forged)
    assert cpp.parse_command(forged) is None
    assert cpp.parse_command(raw) is not None


# --------------------------------------------------------------------- the board's host link
WATCHDOG_MS = 40
U, T, R = (MODE_CODE[m] for m in (MagnetMode.UNTOUCHED, MagnetMode.TOUCHED, MagnetMode.RELEASED))


class _Host:
    """Frames as the Python link writes them, one sequence counter per type (docs/protocol.md)."""

    def __init__(self, first_seq: int = 0):
        self.seq = {MsgType.COMMAND: first_seq, MsgType.HEARTBEAT: first_seq}

    def frame(self, msg_type: MsgType, body: bytes) -> bytes:
        seq = self.seq[msg_type]
        self.seq[msg_type] = (seq + 1) & 0xFF
        return encode_frame(msg_type, seq, body)

    def command(self, speed: float, modes=(MagnetMode.UNTOUCHED,) * 2) -> bytes:
        return self.frame(MsgType.COMMAND, WheelCommand((speed,) * 4, modes).pack())

    def heartbeat(self) -> bytes:
        return self.frame(MsgType.HEARTBEAT, Heartbeat(0).pack())


@pytest.fixture
def board(cpp):
    link = cpp.host_link(WATCHDOG_MS)
    yield link
    link.close()


def test_board_starts_braked_and_only_a_command_releases_the_wheels(board):
    host = _Host()
    assert board.poll(0)  # no host yet: braked
    assert board.push(host.heartbeat(), 1) == 0
    assert board.poll(2)  # a heartbeat is not a command
    assert board.push(host.command(3.0), 3) == 1
    assert not board.poll(4)
    wheels, modes, ack, faults = board.state()
    assert wheels == (3.0,) * 4 and modes == (U, U) and ack == 0 and faults == 0


def test_board_brakes_on_silence_and_a_heartbeat_does_not_restart_the_wheels(board):
    host = _Host()
    board.push(host.command(5.0, (MagnetMode.TOUCHED, MagnetMode.UNTOUCHED)), 0)
    assert not board.poll(WATCHDOG_MS)  # exactly the timeout: still alive
    assert board.poll(WATCHDOG_MS + 1)  # silence: tripped
    wheels, modes, _, _ = board.state()
    assert wheels == (0.0,) * 4 and modes == (T, U)  # the arrays keep their modes
    for t in range(50, 500, 20):  # the host comes back with heartbeats only
        board.push(host.heartbeat(), t)
        assert board.poll(t + 1) and board.state()[0] == (0.0,) * 4
    assert board.push(host.command(2.0), 500) == 1  # the next command drives again
    assert not board.poll(501) and board.state()[0] == (2.0,) * 4


def test_board_forgets_the_hosts_sequence_numbers_after_a_loss(board):
    first = _Host(first_seq=200)
    for t in range(0, 100, 20):
        board.push(first.command(1.0), t)
    assert board.poll(200)  # the host died
    restarted = _Host(first_seq=0)  # 0 is "behind" the last seen 204: refused without a resync
    assert board.push(restarted.command(4.0), 250) == 1
    assert board.state()[0] == (4.0,) * 4


def test_board_never_acts_on_a_rejected_frame_and_says_so(board):
    host = _Host()
    board.push(host.command(1.0), 0)
    board.state()  # clear the fault bits
    corrupt = bytearray(host.command(9.0))
    corrupt[3] ^= 0x40
    assert board.push(bytes(corrupt), 10) == 0
    forged = WheelCommand((1.0,) * 4, (MagnetMode.RELEASED, MagnetMode.TOUCHED)).pack()
    forged = forged[:16] + bytes((R, R)) + forged[18:]
    assert board.push(host.frame(MsgType.COMMAND, forged), 20) == 0
    wheels, modes, ack, faults = board.state()
    assert wheels == (1.0,) * 4 and modes == (U, U) and ack == 0  # nothing applied or acked
    assert faults & Fault.BAD_FRAME
    assert board.state()[3] == 0  # reported once
    assert board.poll(WATCHDOG_MS + 1)  # rejected frames kicked no watchdog
