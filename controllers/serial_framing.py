"""Framing of the host-Arduino link (docs/protocol.md): CRC-16, COBS and a streaming decoder.

A frame on the wire is `COBS(type | seq | body | crc_hi | crc_lo) | 0x00`. The CRC is
CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR),
computed over type, seq and body and sent big-endian. COBS (Cheshire & Baker, 1999) removes
every zero from the frame so the single 0x00 byte that ends it is an unambiguous delimiter: a
receiver that loses sync recovers at the next zero.

This module knows bytes only; message layouts live in `controllers.serial_messages` and the
port in `controllers.serial_transport`.
"""

from __future__ import annotations

import enum
from collections import Counter
from dataclasses import dataclass

CRC_POLY = 0x1021
CRC_INIT = 0xFFFF
MAX_FRAME = 254  # largest decoded frame (type + seq + body + crc) [bytes]
DELIMITER = b"\x00"


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ CRC_POLY) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of `data` (check value of b"123456789" is 0x29B1)."""
    crc = CRC_INIT
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ _TABLE[(crc >> 8) ^ b]
    return crc


def cobs_encode(data: bytes) -> bytes:
    """COBS-encode `data`: the result contains no zero byte and is at most len/254 + 1 longer."""
    out = bytearray()
    block = bytearray()
    full = False  # the last block written was a full 254-byte one (code 255, no zero implied)
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
            full = False
        else:
            block.append(b)
            full = False
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
                full = True
    if not full:  # a frame ending exactly on a full block needs no empty trailer
        out.append(len(block) + 1)
        out += block
    return bytes(out)


class CobsError(ValueError):
    """The bytes between two delimiters are not a valid COBS encoding."""


def cobs_decode(data: bytes) -> bytes:
    """Invert `cobs_encode`; raise `CobsError` on a zero byte or a code that overruns."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsError("zero byte inside a COBS block")
        end = i + code
        if end > n:
            raise CobsError("COBS code runs past the end of the frame")
        block = data[i + 1 : end]
        if 0 in block:
            raise CobsError("zero byte inside a COBS block")
        out += block
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


def encode_frame(msg_type: int, seq: int, body: bytes) -> bytes:
    """One wire frame: COBS of (type, seq, body, CRC) followed by the 0x00 delimiter."""
    if not (0 <= msg_type <= 255 and 0 <= seq <= 255):
        raise ValueError("type and seq are single bytes")
    raw = bytes((msg_type, seq)) + bytes(body)
    if len(raw) + 2 > MAX_FRAME:
        raise ValueError(f"frame of {len(raw) + 2} bytes exceeds {MAX_FRAME}")
    crc = crc16(raw)
    return cobs_encode(raw + bytes((crc >> 8, crc & 0xFF))) + DELIMITER


class Reject(enum.Enum):
    """Why the decoder threw a frame away (each is counted, none is ever acted on)."""

    COBS = "cobs"  # not a valid COBS block
    LENGTH = "length"  # too short, too long, or the wrong body length for its type
    CRC = "crc"  # checksum mismatch
    TYPE = "type"  # a message type this receiver does not know
    SEQUENCE = "sequence"  # duplicate or out-of-order sequence number
    OVERFLOW = "overflow"  # bytes with no delimiter beyond the longest possible frame


@dataclass(frozen=True)
class Frame:
    msg_type: int
    seq: int
    body: bytes


class FrameDecoder:
    """Turn a byte stream into CRC-checked frames; count every rejected one by `Reject` reason.

    `body_lengths` maps each known message type to its fixed body length [bytes]. Sequence
    numbers are checked per type: a frame whose seq is the previous one's or up to 127 behind it
    is rejected; a forward jump is accepted and its size added to `lost`. `resync()` forgets the
    sequence state (after a reconnect the peer may have restarted its counter).
    """

    def __init__(self, body_lengths: dict[int, int]):
        self.body_lengths = dict(body_lengths)
        self.rejected: Counter[Reject] = Counter()
        self.accepted = 0
        self.lost = 0
        self._buf = bytearray()
        self._overflow = False
        self._last_seq: dict[int, int] = {}
        self._max_encoded = MAX_FRAME + MAX_FRAME // 254 + 1

    @property
    def bad_frames(self) -> int:
        return int(sum(self.rejected.values()))

    def resync(self) -> None:
        self._last_seq.clear()
        self._buf.clear()
        self._overflow = False

    def feed(self, data: bytes) -> list[Frame]:
        """Push received bytes; return the frames they completed (bad ones are only counted)."""
        frames = []
        parts = bytes(data).split(DELIMITER)
        for i, part in enumerate(parts):
            if not self._overflow:
                self._buf += part
                if len(self._buf) > self._max_encoded:  # drop everything up to the next zero
                    self.rejected[Reject.OVERFLOW] += 1
                    self._overflow = True
                    self._buf.clear()
            if i == len(parts) - 1:
                break  # no delimiter after the last piece: keep it for the next feed
            if self._overflow:
                self._overflow = False
            elif self._buf:
                frame = self._decode(bytes(self._buf))
                if frame is not None:
                    frames.append(frame)
            self._buf.clear()
        return frames

    def _decode(self, encoded: bytes) -> Frame | None:
        if len(encoded) > self._max_encoded:
            self.rejected[Reject.LENGTH] += 1
            return None
        try:
            raw = cobs_decode(encoded)
        except CobsError:
            self.rejected[Reject.COBS] += 1
            return None
        if len(raw) < 4:
            self.rejected[Reject.LENGTH] += 1
            return None
        if crc16(raw[:-2]) != (raw[-2] << 8 | raw[-1]):
            self.rejected[Reject.CRC] += 1
            return None
        msg_type, seq, body = raw[0], raw[1], raw[2:-2]
        if msg_type not in self.body_lengths:
            self.rejected[Reject.TYPE] += 1
            return None
        if len(body) != self.body_lengths[msg_type]:
            self.rejected[Reject.LENGTH] += 1
            return None
        last = self._last_seq.get(msg_type)
        if last is not None:
            ahead = (seq - last) % 256
            if ahead == 0 or ahead >= 128:
                self.rejected[Reject.SEQUENCE] += 1
                return None
            self.lost += ahead - 1
        self._last_seq[msg_type] = seq
        self.accepted += 1
        return Frame(msg_type, seq, bytes(body))
