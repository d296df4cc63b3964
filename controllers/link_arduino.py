"""The host side of the Arduino link: commands out, telemetry in, heartbeat and link-loss watch.

`ArduinoLink` sits on a `SerialTransport` (bytes) and a `FrameDecoder` (frames); it adds the
link's sequence numbers, the heartbeat, and the link state. The link is *lost* when no valid
TELEMETRY frame has arrived for `timeout_s` of the link's clock (default 0.1 s, at most 0.2 s);
it is *restored* (a reconnect) at the next valid one. A port that fails mid-run is closed and
reopened every `reopen_s`. Nothing here sleeps: `poll(wait_s)` waits for bytes at most `wait_s`
of wall time, so the same code runs lock-step against the twin and live against the robot.

The clock is injected (`time.monotonic` on the robot, the twin's simulated time in the serial
twin), so link-loss detection is measured in the same time the controller runs in.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from controllers.hardware import BackendError
from controllers.serial_framing import FrameDecoder, encode_frame
from controllers.serial_messages import (
    ARDUINO_TO_HOST,
    HOST_TO_ARDUINO,
    Heartbeat,
    MsgType,
    Telemetry,
    WheelCommand,
)
from controllers.serial_transport import PortClosed, SerialTransport

MAX_TIMEOUT_S = 0.2


@dataclass(frozen=True)
class LinkConfig:
    """Port and timing of the Arduino link (times in seconds)."""

    url: str = "/dev/ttyACM0"
    baud: int = 1_000_000
    timeout_s: float = 0.1  # no valid telemetry for this long: link lost
    heartbeat_s: float = 0.05  # send a HEARTBEAT when nothing was sent for this long
    connect_timeout_s: float = 1.0  # wall time allowed for the first telemetry at configure()
    reopen_s: float = 0.1  # retry interval for a port that went away
    trace_len: int = 20_000  # accepted frames kept for diagnostics (each side's last N)

    def validate(self) -> None:
        if not 0.0 < self.timeout_s <= MAX_TIMEOUT_S:
            raise BackendError(f"link timeout {self.timeout_s} s must be in (0, {MAX_TIMEOUT_S}]")


class ArduinoLink:
    """Framed, sequenced, watched link to the Arduino."""

    def __init__(self, config: LinkConfig, clock: Callable[[], float] = time.monotonic):
        config.validate()
        self.config = config
        self.clock = clock
        self.transport = SerialTransport(config.url, config.baud)
        self.decoder = FrameDecoder(ARDUINO_TO_HOST)
        self.telemetry: Telemetry | None = None
        self.ok = False
        self.reconnects = 0
        self.losses = 0
        self.last_detect_s: float | None = None  # last loss: last valid frame -> declared lost
        self.undecodable = 0  # CRC-valid telemetry whose fields were out of range
        self.sent: deque[tuple[int, int, bytes]] = deque(maxlen=config.trace_len)
        self.received: deque[tuple[int, bytes]] = deque(maxlen=config.trace_len)
        self._seq = dict.fromkeys(HOST_TO_ARDUINO, 0)  # one counter per type (docs/protocol.md)
        self._last_tx = -1e9
        self._last_rx = -1e9
        self._next_reopen = -1e9

    @property
    def bad_frames(self) -> int:
        return self.decoder.bad_frames + self.undecodable

    # ------------------------------------------------------------------ lifecycle
    def open(self) -> None:
        """Open the port; send HEARTBEATs until the first valid telemetry (wall-clock bounded)."""
        self.transport.open()
        deadline = time.monotonic() + self.config.connect_timeout_s
        while self.telemetry is None and time.monotonic() < deadline:
            self._send(MsgType.HEARTBEAT, Heartbeat(int(self.clock() * 1000.0)).pack())
            self.poll(wait_s=min(0.05, max(deadline - time.monotonic(), 0.0)))
        if self.telemetry is None:
            self.transport.close()
            cfg = self.config
            raise BackendError(
                f"no valid telemetry on {cfg.url} within {cfg.connect_timeout_s:g} s at "
                f"{cfg.baud} baud (wrong baud rate, or not the ARA firmware?)"
            )

    def close(self) -> None:
        self.transport.close()

    # ------------------------------------------------------------------ traffic
    def send_command(self, command: WheelCommand) -> None:
        self._send(MsgType.COMMAND, command.pack())

    def heartbeat_if_idle(self) -> None:
        now = self.clock()
        if now - self._last_tx >= self.config.heartbeat_s:
            self._send(MsgType.HEARTBEAT, Heartbeat(int(now * 1000.0)).pack())

    def _send(self, msg_type: MsgType, body: bytes) -> None:
        seq = self._seq[msg_type]
        frame = encode_frame(msg_type, seq, body)
        self.sent.append((int(msg_type), seq, body))
        self._seq[msg_type] = (seq + 1) % 256
        self._last_tx = self.clock()
        if not self.transport.is_open:
            return  # the port is away: the frame is lost like on a pulled cable
        try:
            self.transport.write(frame)
        except PortClosed:
            self._port_lost()

    def poll(self, wait_s: float = 0.0) -> Telemetry | None:
        """Read what arrived (waiting up to `wait_s` wall seconds for one telemetry frame).

        Returns the newest valid telemetry of this poll, or None; updates the link state.
        """
        fresh = None
        if not self.transport.is_open:
            self._try_reopen()
        deadline = time.monotonic() + wait_s
        while self.transport.is_open:
            remaining = deadline - time.monotonic()
            try:
                data = self.transport.read(remaining if fresh is None else 0.0)
            except PortClosed:
                self._port_lost()
                break
            for frame in self.decoder.feed(data):
                try:
                    telemetry = Telemetry.unpack(frame.body)
                except ValueError:
                    self.undecodable += 1
                    continue
                fresh = telemetry
                self.received.append((frame.seq, frame.body))
            if not data or remaining <= 0.0:
                break
        if fresh is not None:
            self.telemetry = fresh
            self._last_rx = self.clock()
            if not self.ok:
                if self.losses:
                    self.reconnects += 1
                self.ok = True
        elif self.ok and self.clock() - self._last_rx > self.config.timeout_s:
            self._declare_lost()
        return fresh

    # ------------------------------------------------------------------ link state
    def _declare_lost(self) -> None:
        self.ok = False
        self.losses += 1
        self.last_detect_s = self.clock() - self._last_rx
        self.decoder.resync()

    def _port_lost(self) -> None:
        self.transport.close()
        self._next_reopen = self.clock() + self.config.reopen_s
        if self.ok:
            self._declare_lost()

    def _try_reopen(self) -> None:
        if self.clock() < self._next_reopen:
            return
        self._next_reopen = self.clock() + self.config.reopen_s
        try:
            self.transport.open()
        except BackendError:
            return
        self.decoder.resync()
