"""The host's Arduino link on `loop://` with a hand-driven clock: loss detection and recovery."""

from __future__ import annotations

import pytest

from controllers.hardware import BackendError, MagnetMode
from controllers.link_arduino import ArduinoLink, LinkConfig
from controllers.serial_framing import encode_frame
from controllers.serial_messages import Fault, MsgType, Telemetry


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def telemetry_frame(seq: int, t_us: int) -> bytes:
    body = Telemetry(
        t_us, 0, (0.0,) * 4, (0.0,) * 4, (0.001, 0.001), (0.0, 0.0),
        (MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED), Fault(0),
        (1.0, 0.0, 0.0, 0.0) * 2, (0.0,) * 6, (0.0,) * 6,
    ).pack()  # fmt: skip
    return encode_frame(MsgType.TELEMETRY, seq, body)


def test_loss_is_declared_after_the_timeout_and_restored_by_the_next_frame():
    clock = Clock()
    link = ArduinoLink(LinkConfig(url="loop://", timeout_s=0.1), clock)
    link.transport.open()  # loop:// hands back what is written: we play the Arduino
    port = link.transport.port
    try:
        seq = 0
        for k in range(5):  # 50 Hz telemetry
            clock.t = 0.02 * k
            port.write(telemetry_frame(seq, k))
            seq += 1
            assert link.poll(0.05) is not None and link.ok
        last_rx = clock.t
        while link.ok:  # the board goes quiet
            clock.t += 0.02
            assert link.poll(0.0) is None
        assert clock.t - last_rx > 0.1 and link.last_detect_s <= 0.2
        assert link.losses == 1 and link.reconnects == 0
        port.write(telemetry_frame(200, 99))  # restarted counter: accepted after a loss
        clock.t += 0.02
        assert link.poll(0.05) is not None and link.ok and link.reconnects == 1
        assert link.bad_frames == 0
    finally:
        link.close()


def test_link_rejects_a_timeout_beyond_200_ms():
    with pytest.raises(BackendError, match="timeout"):
        ArduinoLink(LinkConfig(url="loop://", timeout_s=0.25))


def test_open_fails_in_one_line_without_telemetry():
    link = ArduinoLink(LinkConfig(url="loop://", connect_timeout_s=0.1))
    with pytest.raises(BackendError, match="no valid telemetry.*wrong baud"):
        link.open()
    assert not link.transport.is_open


def test_heartbeat_only_when_the_host_was_idle_for_50_ms():
    clock = Clock()
    link = ArduinoLink(LinkConfig(url="loop://", heartbeat_s=0.05), clock)
    link.transport.open()
    try:
        link.heartbeat_if_idle()  # never sent anything: a heartbeat goes out
        clock.t = 0.03
        link.heartbeat_if_idle()  # 30 ms since: nothing
        clock.t = 0.081
        link.heartbeat_if_idle()
        assert [(t, s) for t, s, _ in link.sent] == [(MsgType.HEARTBEAT, 0), (MsgType.HEARTBEAT, 1)]
        wire = link.transport.port.read(1000)
        assert wire.count(b"\x00") == 2
    finally:
        link.close()
