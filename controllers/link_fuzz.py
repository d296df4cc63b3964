"""Fuzzing the frame decoders (Python and the firmware's C++) against an independent oracle.

The oracle decodes a byte stream with the third-party `cobs` package and checks CRCs with the
`crc` package (its CRC-16/CCITT-FALSE, there called IBM-3740), then applies the protocol's
length, type and sequence rules (docs/protocol.md). A decoder passes an example when it neither
crashes nor accepts anything the oracle does not, in the same order. Streams mix valid frames,
frames with random bit flips, truncations, runs longer than any frame and random bytes;
hypothesis chooses the pieces and the seed of their bytes. Used by tests (few examples) and
by `ara-sim bench link` (>= 100,000); `hypothesis`, `cobs` and `crc` are test dependencies.
"""

from __future__ import annotations

import random

from controllers.serial_framing import MAX_FRAME, FrameDecoder, encode_frame
from controllers.serial_messages import BODY_LENGTHS

ALL_TYPES = {int(t): n for t, n in BODY_LENGTHS.items()}
MAX_ENCODED = MAX_FRAME + MAX_FRAME // 254 + 1


_CALC = []


def _calculator():
    """The `crc` package's CRC-16/CCITT-FALSE (its IBM-3740: poly 0x1021, init 0xFFFF)."""
    if not _CALC:
        from crc import Calculator, Crc16

        _CALC.append(Calculator(Crc16.IBM_3740, optimized=True))
    return _CALC[0]


def oracle(stream: bytes, body_lengths: dict[int, int]) -> list[bytes]:
    """The raw frames (type, seq, body, crc) a correct decoder accepts from `stream`, in order."""
    from cobs import cobs

    calc = _calculator()
    accepted, last = [], {}
    *segments, _tail = stream.split(b"\x00")
    for seg in segments:
        if not seg or len(seg) > MAX_ENCODED:
            continue
        try:
            raw = cobs.decode(seg)
        except cobs.DecodeError:
            continue
        if not 4 <= len(raw) <= MAX_FRAME:
            continue
        if calc.checksum(raw[:-2]) != int.from_bytes(raw[-2:], "big"):
            continue
        msg_type, seq = raw[0], raw[1]
        if body_lengths.get(msg_type) != len(raw) - 4:
            continue
        if msg_type in last and (
            (seq - last[msg_type]) % 256 == 0 or (seq - last[msg_type]) % 256 >= 128
        ):
            continue
        last[msg_type] = seq
        accepted.append(bytes(raw))
    return accepted


def python_accepts(stream: bytes, body_lengths: dict[int, int], chunk: int) -> list[bytes]:
    """Run the Python decoder over `stream` fed in `chunk`-byte pieces; raw accepted frames."""
    calc = _calculator()
    decoder = FrameDecoder(body_lengths)
    out = []
    for i in range(0, len(stream), max(chunk, 1)):
        for f in decoder.feed(stream[i : i + max(chunk, 1)]):
            head = bytes((f.msg_type, f.seq)) + f.body
            out.append(head + calc.checksum(head).to_bytes(2, "big"))
    return out


PIECES = ("frame", "flipped", "truncated", "random", "long")


def make_stream(seed: int, kinds: list[str]) -> bytes:
    """A stream of pieces of the given kinds, their bytes drawn from `random.Random(seed)`."""
    rng = random.Random(seed)
    types = sorted(ALL_TYPES) + [0x00, 0x55, 0xFF]
    out = bytearray()
    for kind in kinds:
        if kind == "random":
            out += rng.randbytes(rng.randint(0, 64))
            continue
        if kind == "long":
            out += rng.randbytes(rng.randint(255, 300)).replace(b"\x00", b"\x01")
            continue
        t = rng.choice(types)
        n = ALL_TYPES.get(t, 3) if rng.random() < 0.8 else rng.randint(0, 40)
        frame = bytearray(encode_frame(t, rng.randint(0, 255), rng.randbytes(n)))
        if kind == "flipped":
            for _ in range(rng.randint(1, 4)):
                frame[rng.randrange(len(frame))] ^= rng.randint(1, 255)
        elif kind == "truncated":
            del frame[rng.randint(0, len(frame) - 1) :]
        out += frame
    return bytes(out)


def strategies():
    """The hypothesis strategy of fuzz cases: (stream, feed chunk size [bytes])."""
    from hypothesis import strategies as st

    kinds = st.lists(st.sampled_from(PIECES), max_size=6)
    stream = st.builds(make_stream, st.integers(0, 2**32 - 1), kinds)
    return st.tuples(stream, st.integers(1, 64))


def run(examples: int, cpp=None, seed: int = 0) -> dict:
    """Fuzz `examples` streams through the Python decoder (and `cpp`, a CppLink, if given).

    Raises AssertionError on the first disagreement with the oracle; returns counts.
    """
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as hseed

    stats = {"examples": 0, "frames_accepted": 0, "bytes": 0}

    @hseed(seed)
    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(strategies())
    def check(case: tuple[bytes, int]) -> None:
        stream, chunk = case
        expected = oracle(stream, ALL_TYPES)
        got = python_accepts(stream, ALL_TYPES, chunk)
        assert got == expected, "Python decoder disagrees with the oracle"
        if cpp is not None:
            decoder = cpp.decoder(ALL_TYPES)
            try:
                got_cpp = decoder.feed(stream)  # the firmware decodes byte by byte anyway
            finally:
                decoder.close()
            assert got_cpp == expected, "C++ decoder disagrees with the oracle"
        stats["examples"] += 1
        stats["frames_accepted"] += len(expected)
        stats["bytes"] += len(stream)

    check()
    return stats
