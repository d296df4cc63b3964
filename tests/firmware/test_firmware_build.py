"""The sketch builds for the Mega 2560 (avr-g++, the Debian Arduino core) and fits the board;
its plain C++ control helpers (quadrature decoder, attitude filter), built with g++ on the host,
against independent truth (a random walk of encoder counts; scipy's rotations)."""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
G = 9.80665


def _avr_tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:  # `make setup` installs gcc-avr, avr-libc and arduino-core-avr
        pytest.fail(f"{name} is not installed: run 'make setup'")
    return path


@pytest.fixture(scope="module")
def image(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("avr")
    done = subprocess.run(
        [sys.executable, str(FIRMWARE / "build.py"), "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_the_sketch_builds_for_the_mega_and_fits(image):
    assert Path(image["hex"]).stat().st_size > 0
    assert 0 < image["flash_bytes"] <= image["flash_limit_bytes"]
    assert image["ram_bytes"] + image["stack_reserve_bytes"] <= image["ram_limit_bytes"]
    symbols = subprocess.run(
        [_avr_tool("avr-nm"), image["elf"]], capture_output=True, text=True, check=True
    ).stdout.split()
    # ATmega2560 vectors: 9 PCINT0 (lift encoders), 11 PCINT2 (wheel encoders), 23 TIMER0_OVF
    # (millis), 25 USART0_RX (the host link), 39 TWI (the sensors' I2C)
    for vector in ("__vector_9", "__vector_11", "__vector_23", "__vector_25", "__vector_39"):
        assert vector in symbols, vector
    assert "setup" in symbols and "loop" in symbols


def test_a_missing_core_is_one_line_and_exit_2(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            str(FIRMWARE / "build.py"),
            "--out",
            str(tmp_path / "o"),
            "--core",
            str(tmp_path / "no-core"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "o" / "ara_firmware.hex").exists()


# --------------------------------------------------------------------- host-built src/control
_f32p = ctypes.POINTER(ctypes.c_float)


@pytest.fixture(scope="module")
def control(tmp_path_factory):
    gxx = shutil.which("g++")
    assert gxx, "g++ is needed to build the firmware's host tests"
    lib = tmp_path_factory.mktemp("control") / "libcontrol.so"
    srcs = [FIRMWARE / "ara_firmware/src/control/attitude.cpp", FIRMWARE / "host/control_capi.cpp"]
    cmd = [
        gxx,
        "-std=c++11",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-shared",
        "-fPIC",
        "-o",
        str(lib),
        *map(str, srcs),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    L = ctypes.CDLL(str(lib))
    L.ara_attitude_new.restype = ctypes.c_void_p
    L.ara_attitude_new.argtypes = [ctypes.c_float, ctypes.c_float]
    L.ara_attitude_free.argtypes = [ctypes.c_void_p]
    L.ara_attitude_update.argtypes = [
        ctypes.c_void_p,
        _f32p,
        _f32p,
        ctypes.c_float,
        ctypes.c_size_t,
    ]
    L.ara_attitude_q.argtypes = [ctypes.c_void_p, _f32p]
    L.ara_attitude_align.restype = ctypes.c_bool
    L.ara_attitude_align.argtypes = [ctypes.c_void_p, _f32p]
    L.ara_quadrature_run.restype = ctypes.c_int32
    L.ara_quadrature_run.argtypes = [
        ctypes.POINTER(ctypes.c_uint8),
        ctypes.c_size_t,
        ctypes.POINTER(ctypes.c_uint16),
    ]
    return L


PHASE_STATE = np.array([0, 1, 3, 2], np.uint8)  # A | B << 1 at quarter-cycle phases 0..3


def _quadrature(L, states: np.ndarray) -> tuple[int, int]:
    buf = np.ascontiguousarray(states, np.uint8)
    errors = ctypes.c_uint16()
    count = L.ara_quadrature_run(
        buf.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)), buf.size, ctypes.byref(errors)
    )
    return count, errors.value


@pytest.mark.parametrize("seed", range(5))
def test_quadrature_counts_a_random_walk_exactly(control, seed):
    rng = np.random.default_rng(seed)
    steps = rng.choice([-1, 0, 1], size=5000, p=[0.3, 0.2, 0.5])
    position = np.concatenate([[0], np.cumsum(steps)]) + 4 * 1000  # any start phase
    count, errors = _quadrature(control, PHASE_STATE[position % 4])
    assert (count, errors) == (int(position[-1] - position[0]), 0)


def test_quadrature_counts_no_skipped_edge_and_flags_it(control):
    position = np.array([0, 1, 2, 4, 5, 3, 2])  # 2 -> 4 and 5 -> 3 skip an edge
    count, errors = _quadrature(control, PHASE_STATE[position % 4])
    assert errors == 2
    assert count == (1 + 1 + 0 + 1 + 0 - 1)  # the two skips count nothing


class _Attitude:
    def __init__(self, L, kp=2.0, ki=0.05):
        self.L, self.ptr = L, L.ara_attitude_new(kp, ki)

    def run(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> None:
        g = np.ascontiguousarray(gyro, np.float32)
        a = np.ascontiguousarray(accel, np.float32)
        self.L.ara_attitude_update(
            self.ptr, g.ctypes.data_as(_f32p), a.ctypes.data_as(_f32p), dt, len(g)
        )

    def align(self, accel) -> bool:
        a = np.ascontiguousarray(accel, np.float32)
        return self.L.ara_attitude_align(self.ptr, a.ctypes.data_as(_f32p))

    @property
    def rotation(self) -> Rotation:
        q = (ctypes.c_float * 4)()
        self.L.ara_attitude_q(self.ptr, q)
        w, x, y, z = q
        return Rotation.from_quat([x, y, z, w])

    def __del__(self):
        self.L.ara_attitude_free(self.ptr)


def _up_error_deg(a: Rotation, b: Rotation) -> float:
    """Angle between the two estimates of world-up seen from the foot (roll and pitch only)."""
    ua, ub = a.inv().apply([0, 0, 1]), b.inv().apply([0, 0, 1])
    return float(np.degrees(np.arccos(np.clip(ua @ ub, -1, 1))))


def _imu(truth: list[Rotation], dt: float, bias=(0.0, 0.0, 0.0)):
    """Gyro (body rates between samples) and accelerometer (gravity only) from a trajectory."""
    gyro = np.array(
        [(r0.inv() * r1).as_rotvec() / dt for r0, r1 in zip(truth[:-1], truth[1:], strict=True)]
    )
    accel = np.array([r.inv().apply([0, 0, G]) for r in truth[1:]])
    return gyro + np.asarray(bias), accel


@pytest.mark.parametrize("euler", [(20, -35, 50), (0, 0, 0), (-170, 10, 0), (5, 89, 0)])
def test_attitude_aligns_to_gravity_and_stays(control, euler):
    tilt = Rotation.from_euler("xyz", euler, degrees=True)
    est = _Attitude(control)
    up = tilt.inv().apply([0, 0, G])
    assert est.align(up)
    assert _up_error_deg(est.rotation, tilt) < 0.01
    est.run(np.zeros((2500, 3)), np.tile(up, (2500, 1)), 0.004)  # 10 s at rest
    assert _up_error_deg(est.rotation, tilt) < 0.01
    assert not est.align([0.0, 0.0, 1.3 * G])  # not at rest: refused


def test_attitude_converges_from_a_wrong_start_without_winding_up(control):
    tilt = Rotation.from_euler("xyz", [20, -35, 50], degrees=True)
    est = _Attitude(control)  # starts level: 40 deg off
    n, dt = 5000, 0.004  # 20 s at the sketch's 250 Hz
    est.run(np.zeros((n, 3)), np.tile(tilt.inv().apply([0, 0, G]), (n, 1)), dt)
    assert _up_error_deg(est.rotation, tilt) < 0.1


def test_attitude_follows_a_tumbling_foot(control):
    """Rates about every axis (a foot swung by the arm), gravity-consistent accelerometer: the
    estimate follows scipy's integration of the same motion, yaw included (no drift: no bias)."""
    dt, n = 0.004, 1000
    t = np.arange(n + 1) * dt
    rates = np.stack([0.6 * np.sin(1.3 * t), 0.4 * np.cos(0.7 * t), 0.5 + 0 * t], axis=1)
    truth = [Rotation.identity()]
    for w in rates[:-1]:
        truth.append(truth[-1] * Rotation.from_rotvec(w * dt))
    est = _Attitude(control)
    est.run(*_imu(truth, dt), dt)
    error = (est.rotation.inv() * truth[-1]).magnitude()
    assert np.degrees(error) < 0.5


def test_attitude_trusts_no_accelerometer_while_the_foot_accelerates(control):
    est = _Attitude(control)
    n, dt = 500, 0.004
    shaken = np.tile([6.0, 0.0, G], (n, 1))  # 1.17 g: a push, not gravity
    est.run(np.zeros((n, 3)), shaken, dt)
    assert est.rotation.magnitude() < 1e-6  # nothing to integrate, nothing corrected


@pytest.mark.parametrize("ki, within_deg", [(0.05, 0.02), (0.0, None)])
def test_attitude_learns_a_gyro_bias_out_of_roll_and_pitch(control, ki, within_deg):
    """A resting foot, gyro biased 0.022 rad/s: the proportional term alone leaves bias / kp
    (0.64 deg) of tilt; the integral term learns the bias (slowest mode ki / kp: 40 s)."""
    dt, n = 0.004, 50000  # 200 s
    truth = [Rotation.identity()] * (n + 1)
    est = _Attitude(control, kp=2.0, ki=ki)
    est.run(*_imu(truth, dt, bias=(0.01, -0.02, 0.0)), dt)
    error = _up_error_deg(est.rotation, truth[-1])
    if within_deg is None:
        assert error == pytest.approx(np.degrees(np.hypot(0.01, 0.02) / 2.0), rel=0.02)
    else:
        assert error < within_deg
