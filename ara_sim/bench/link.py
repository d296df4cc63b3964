"""`ara-sim bench link`: the serial link's speed over a pty, and the decoder fuzz campaign.

- Round trip: the host's Arduino link sends a HEARTBEAT over a pseudo-terminal and waits for
  the firmware twin's TELEMETRY answer (decoded and CRC-checked); median over many, against the
  issue's 5 ms limit.
- Throughput: TELEMETRY frames pushed through a pty and decoded by the host's decoder, per
  second, against the 50 frames/s the protocol needs.
- Tick cost: one control tick of the serial twin against one of the in-process twin, same
  world and command, measured in the same run.
- Fuzz: the Python and the g++-built C++ frame decoders against the `cobs`/`crc` oracle
  (`controllers.link_fuzz`): 100,000 hypothesis examples each (2,000 with `--quick`).
"""

from __future__ import annotations

import os
import select
import statistics
import tempfile
import threading
import time
import tty

from ara_sim import AraError
from ara_sim.serial_backend import SerialTwinBackend
from ara_sim.sim_backend import SimBackend, SimConfig
from controllers import link_cpp, link_fuzz
from controllers.hardware import Command, MagnetMode
from controllers.serial_framing import FrameDecoder, encode_frame
from controllers.serial_messages import ARDUINO_TO_HOST, Heartbeat, MsgType
from scenes.fixtures import build_fixture

ROUNDTRIP_LIMIT_MS = 5.0
NEEDED_FRAMES_PER_S = 50.0
FUZZ_EXAMPLES = 100_000


class BenchError(AraError):
    """A benchmark could not complete its measurement."""


def _roundtrips(backend: SerialTwinBackend, n: int) -> list[float]:
    link, firmware = backend.host.link, backend.firmware
    stop = threading.Event()

    def answer() -> None:
        while not stop.is_set():
            firmware.serve_idle(0.01)

    helper = threading.Thread(target=answer, daemon=True)
    helper.start()
    times = []
    try:
        for k in range(n):
            t = time.perf_counter()
            link._send(MsgType.HEARTBEAT, Heartbeat(k).pack())
            deadline = time.monotonic() + 1.0
            while link.poll(0.05) is None:
                if time.monotonic() > deadline:
                    raise BenchError("round trip: the firmware twin did not answer within 1 s")
            times.append((time.perf_counter() - t) * 1000.0)
    finally:
        stop.set()
        helper.join()
    return times


def _throughput(n_frames: int, batch: int = 16) -> float:
    """Frames per second through a pty into the host decoder (seq numbers run on mod 256)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        frames = [encode_frame(MsgType.TELEMETRY, k, bytes(136)) for k in range(256)]
        chunks = [b"".join(frames[i : i + batch]) for i in range(0, 256, batch)]
        decoder = FrameDecoder(ARDUINO_TO_HOST)
        t = time.perf_counter()
        done = 0
        while done < n_frames:
            os.write(master, chunks[(done // batch) % len(chunks)])
            got = 0
            while got < batch:
                if not select.select([slave], [], [], 1.0)[0]:
                    raise BenchError("pty throughput: frames went missing")
                got += len(decoder.feed(os.read(slave, 65536)))
            done += got
        return done / (time.perf_counter() - t)
    finally:
        os.close(master)
        os.close(slave)


def _tick_ms(backend, ticks: int) -> float:
    backend.activate()
    command = Command((1.0,) * 4, None, (MagnetMode.UNTOUCHED,) * 2)
    backend.read()
    t = time.perf_counter()
    for _ in range(ticks):
        backend.write(command)
        backend.read()
    return (time.perf_counter() - t) * 1000.0 / ticks


def run(quick: bool = False) -> dict:
    spec = build_fixture("wall", 0)
    serial = SerialTwinBackend(spec, SimConfig(seed=0))
    serial.configure()
    try:
        trips = _roundtrips(serial, 50 if quick else 300)
        serial_tick = _tick_ms(serial, 50 if quick else 250)
    finally:
        serial.close()
    sim = SimBackend(spec, SimConfig(seed=0))
    sim.configure()
    sim_tick = _tick_ms(sim, 50 if quick else 250)
    sim.close()
    fps = _throughput(2_000 if quick else 20_000)
    examples = 2_000 if quick else FUZZ_EXAMPLES
    with tempfile.TemporaryDirectory(prefix="ara-link-") as tmp:
        cpp = link_cpp.CppLink(link_cpp.build(tmp))
        t = time.perf_counter()
        fuzz = link_fuzz.run(examples, cpp=cpp, seed=0)
        fuzz_s = time.perf_counter() - t
    rt = statistics.median(trips)
    return {
        "roundtrip_ms_median": rt,
        "roundtrip_ms_p95": statistics.quantiles(trips, n=20)[-1],
        "roundtrip_limit_ms": ROUNDTRIP_LIMIT_MS,
        "roundtrip_vs_limit": rt / ROUNDTRIP_LIMIT_MS,
        "frames_per_s": fps,
        "frames_per_s_needed": NEEDED_FRAMES_PER_S,
        "frames_per_s_vs_needed": fps / NEEDED_FRAMES_PER_S,
        "serial_tick_ms": serial_tick,
        "sim_tick_ms": sim_tick,
        "serial_vs_sim_tick": serial_tick / sim_tick,
        "fuzz_examples_python": fuzz["examples"],
        "fuzz_examples_cpp": fuzz["examples"],
        "fuzz_frames_accepted": fuzz["frames_accepted"],
        "fuzz_bytes": fuzz["bytes"],
        "fuzz_s": fuzz_s,
    }
