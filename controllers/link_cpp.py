"""The firmware's C++ link codec (firmware/ara_firmware/src/link), built with g++ and loaded.

For the host test suite and `ara-sim bench link`: `build(out_dir)` compiles `ara_link.cpp` and
the C ABI shim `firmware/host/link_capi.cpp` into a shared library with warnings as errors;
`CppLink` calls it through ctypes with the same shapes as the Python codec, so the two can be fed
the same bytes and compared.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

from controllers.hardware import BackendError

FIRMWARE_DIR = Path(__file__).resolve().parent.parent / "firmware"
SOURCES = (FIRMWARE_DIR / "ara_firmware/src/link/ara_link.cpp", FIRMWARE_DIR / "host/link_capi.cpp")
FLAGS = ("-std=c++17", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC")
TELEMETRY_VALUES = 37
_u8p = ctypes.POINTER(ctypes.c_uint8)


def build(out_dir: str | Path) -> Path:
    """Compile the codec into `out_dir`/libaralink.so; raise BackendError if g++ fails."""
    compiler = shutil.which("g++")
    if compiler is None:
        raise BackendError("g++ is not installed: cannot build the firmware codec")
    lib = Path(out_dir) / "libaralink.so"
    cmd = [compiler, *FLAGS, "-o", str(lib), *map(str, SOURCES)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise BackendError(f"g++ failed on the firmware codec: {done.stderr.strip()[:400]}")
    return lib


def _buf(data: bytes) -> ctypes.Array:
    return (ctypes.c_uint8 * max(len(data), 1)).from_buffer_copy(data or b"\x00")


class CppLink:
    """ctypes view of libaralink.so."""

    def __init__(self, path: str | Path):
        self.lib = ctypes.CDLL(str(path))
        L = self.lib
        L.ara_crc16.restype = ctypes.c_uint16
        L.ara_crc16.argtypes = [_u8p, ctypes.c_size_t]
        L.ara_cobs_encode.restype = ctypes.c_size_t
        L.ara_cobs_encode.argtypes = [_u8p, ctypes.c_size_t, _u8p]
        L.ara_cobs_decode.restype = ctypes.c_int
        L.ara_cobs_decode.argtypes = [_u8p, ctypes.c_size_t, _u8p]
        L.ara_encode_frame.restype = ctypes.c_size_t
        L.ara_encode_frame.argtypes = [ctypes.c_uint8, ctypes.c_uint8, _u8p, ctypes.c_size_t, _u8p]
        L.ara_decoder_new.restype = ctypes.c_void_p
        L.ara_decoder_new.argtypes = [_u8p, _u8p, ctypes.c_size_t]
        L.ara_decoder_free.argtypes = [ctypes.c_void_p]
        L.ara_decoder_rejected.restype = ctypes.c_uint32
        L.ara_decoder_rejected.argtypes = [ctypes.c_void_p, ctypes.c_int]
        L.ara_decoder_feed.restype = ctypes.c_int
        L.ara_decoder_feed.argtypes = [
            ctypes.c_void_p, _u8p, ctypes.c_size_t, _u8p, ctypes.c_size_t,
            ctypes.POINTER(ctypes.c_size_t),
        ]  # fmt: skip
        L.ara_parse_command.restype = ctypes.c_int
        L.ara_parse_command.argtypes = [_u8p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_float), _u8p]
        L.ara_telemetry_frame.restype = ctypes.c_size_t
        L.ara_telemetry_frame.argtypes = [ctypes.c_uint8, ctypes.POINTER(ctypes.c_double), _u8p]
        L.ara_watchdog_new.restype = ctypes.c_void_p
        L.ara_watchdog_new.argtypes = [ctypes.c_uint32]
        L.ara_watchdog_free.argtypes = [ctypes.c_void_p]
        L.ara_watchdog_kick.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
        L.ara_watchdog_expired.restype = ctypes.c_int
        L.ara_watchdog_expired.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
        L.ara_hostlink_new.restype = ctypes.c_void_p
        L.ara_hostlink_new.argtypes = [ctypes.c_uint32]
        L.ara_hostlink_free.argtypes = [ctypes.c_void_p]
        L.ara_hostlink_push.restype = ctypes.c_int
        L.ara_hostlink_push.argtypes = [ctypes.c_void_p, _u8p, ctypes.c_size_t, ctypes.c_uint32]
        L.ara_hostlink_poll.restype = ctypes.c_int
        L.ara_hostlink_poll.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
        L.ara_hostlink_state.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_float), _u8p,
                                         _u8p, _u8p]  # fmt: skip

    def crc16(self, data: bytes) -> int:
        return self.lib.ara_crc16(_buf(data), len(data))

    def cobs_encode(self, data: bytes) -> bytes:
        out = (ctypes.c_uint8 * (len(data) + len(data) // 254 + 2))()
        n = self.lib.ara_cobs_encode(_buf(data), len(data), out)
        return bytes(out[:n])

    def cobs_decode(self, data: bytes) -> bytes | None:
        out = (ctypes.c_uint8 * (len(data) + 1))()
        n = self.lib.ara_cobs_decode(_buf(data), len(data), out)
        return None if n < 0 else bytes(out[:n])

    def encode_frame(self, msg_type: int, seq: int, body: bytes) -> bytes:
        out = (ctypes.c_uint8 * 260)()
        n = self.lib.ara_encode_frame(msg_type, seq, _buf(body), len(body), out)
        return bytes(out[:n])

    def parse_command(self, body: bytes) -> tuple[tuple[float, ...], tuple[int, int]] | None:
        speeds, modes = (ctypes.c_float * 4)(), (ctypes.c_uint8 * 2)()
        if not self.lib.ara_parse_command(_buf(body), len(body), speeds, modes):
            return None
        return tuple(speeds), (modes[0], modes[1])

    def telemetry_frame(self, seq: int, values: list[float]) -> bytes:
        if len(values) != TELEMETRY_VALUES:
            raise ValueError(f"telemetry takes {TELEMETRY_VALUES} values")
        out = (ctypes.c_uint8 * 260)()
        n = self.lib.ara_telemetry_frame(seq, (ctypes.c_double * TELEMETRY_VALUES)(*values), out)
        return bytes(out[:n])

    def decoder(self, body_lengths: dict[int, int]) -> CppDecoder:
        return CppDecoder(self, body_lengths)

    def watchdog(self, timeout_ms: int) -> CppWatchdog:
        return CppWatchdog(self, timeout_ms)

    def host_link(self, watchdog_ms: int) -> CppHostLink:
        return CppHostLink(self, watchdog_ms)


class CppDecoder:
    """The firmware's streaming `FrameDecoder`; `feed()` returns accepted raw frames (CRC kept)."""

    REASONS = ("cobs", "length", "crc", "type", "sequence", "overflow")

    def __init__(self, link: CppLink, body_lengths: dict[int, int]):
        self.lib = link.lib
        types, lengths = bytes(body_lengths), bytes(body_lengths.values())
        self.handle = self.lib.ara_decoder_new(_buf(types), _buf(lengths), len(types))

    def close(self) -> None:
        if self.handle:
            self.lib.ara_decoder_free(self.handle)
            self.handle = None

    def feed(self, data: bytes) -> list[bytes]:
        cap = 256 * (len(data) // 4 + 2)
        out = (ctypes.c_uint8 * cap)()
        used = ctypes.c_size_t(0)
        count = self.lib.ara_decoder_feed(
            self.handle, _buf(data), len(data), out, cap, ctypes.byref(used)
        )
        if count < 0:
            raise BackendError("decoder output buffer too small")
        frames, i, raw = [], 0, bytes(out[: used.value])
        while i < len(raw):
            n = raw[i]
            frames.append(raw[i + 1 : i + 1 + n])
            i += 1 + n
        return frames

    def rejected(self) -> dict[str, int]:
        return {
            r: self.lib.ara_decoder_rejected(self.handle, k) for k, r in enumerate(self.REASONS)
        }


class CppWatchdog:
    def __init__(self, link: CppLink, timeout_ms: int):
        self.lib = link.lib
        self.handle = self.lib.ara_watchdog_new(timeout_ms)

    def close(self) -> None:
        if self.handle:
            self.lib.ara_watchdog_free(self.handle)
            self.handle = None

    def kick(self, now_ms: int) -> None:
        self.lib.ara_watchdog_kick(self.handle, now_ms & 0xFFFFFFFF)

    def expired(self, now_ms: int) -> bool:
        return bool(self.lib.ara_watchdog_expired(self.handle, now_ms & 0xFFFFFFFF))


class CppHostLink:
    """The board's handling of the host's bytes (`ara::HostLink`): what it applies and when."""

    def __init__(self, link: CppLink, watchdog_ms: int):
        self.lib = link.lib
        self.handle = self.lib.ara_hostlink_new(watchdog_ms)

    def close(self) -> None:
        if self.handle:
            self.lib.ara_hostlink_free(self.handle)
            self.handle = None

    def push(self, data: bytes, now_ms: int) -> int:
        """Bytes received at `now_ms`; returns how many COMMANDs were applied."""
        return self.lib.ara_hostlink_push(self.handle, _buf(data), len(data), now_ms & 0xFFFFFFFF)

    def poll(self, now_ms: int) -> bool:
        """The loop's watchdog check; True while the wheels are braked."""
        return bool(self.lib.ara_hostlink_poll(self.handle, now_ms & 0xFFFFFFFF))

    def state(self) -> tuple[tuple[float, ...], tuple[int, int], int, int]:
        """(wheel targets, mode codes, ack seq, fault bits since the last call)."""
        wheels, modes = (ctypes.c_float * 4)(), (ctypes.c_uint8 * 2)()
        ack, faults = ctypes.c_uint8(), ctypes.c_uint8()
        self.lib.ara_hostlink_state(
            self.handle, wheels, modes, ctypes.byref(ack), ctypes.byref(faults)
        )
        return tuple(wheels), (modes[0], modes[1]), ack.value, faults.value
