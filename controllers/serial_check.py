"""`python -m controllers.serial_check`: open the robot's two ports and report the link.

    python -m controllers.serial_check --arduino /dev/ttyACM0 --dynamixel /dev/ttyUSB0 [--baud N]

Configures a `RobotBackend` (Arduino handshake, ping of servos 1-6, and writing their profile
velocity, as every run does), reads one observation, prints one line and closes. On bad input
(a port that does not exist, is busy, or answers nothing valid at the given baud rate) it prints
one line to stderr and exits 2, never a traceback; 0 when the robot answered.
"""

from __future__ import annotations

import argparse
import sys

from controllers.hardware import BackendError
from controllers.link_arduino import LinkConfig
from controllers.serial_robot import RobotBackend, RobotConfig

EXIT_BAD_INPUT = 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The check's options, shared with `ara-sim link-check`."""
    parser.add_argument(
        "--arduino",
        default="/dev/ttyACM0",
        help="Arduino port or pyserial URL (default %(default)s)",
    )
    parser.add_argument(
        "--dynamixel", default="/dev/ttyUSB0", help="Dynamixel bus port (default %(default)s)"
    )
    parser.add_argument(
        "--baud", type=int, default=1_000_000, help="Arduino baud rate (default %(default)s)"
    )
    parser.add_argument(
        "--connect-timeout",
        type=float,
        default=1.0,
        metavar="S",
        help="how long to wait for the Arduino's first telemetry, in (0, 30] s (default 1)",
    )


def main(argv: list[str] | None = None, prog: str = "serial_check") -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    add_arguments(parser)
    return check(parser.parse_args(argv), prog)


def check(args: argparse.Namespace, prog: str = "serial_check") -> int:
    """Open the link described by `args` (from `add_arguments`), print one line; 0 or 2."""
    if not 0.0 < args.connect_timeout <= 30.0:  # also refuses NaN
        sys.stderr.write(f"{prog}: error: --connect-timeout must be in (0, 30] s\n")
        return EXIT_BAD_INPUT
    if args.baud <= 0:
        sys.stderr.write(f"{prog}: error: --baud must be positive\n")
        return EXIT_BAD_INPUT
    config = RobotConfig(
        link=LinkConfig(url=args.arduino, baud=args.baud, connect_timeout_s=args.connect_timeout),
        dynamixel_url=args.dynamixel,
    )
    backend = None
    try:
        backend = RobotBackend(config)
        backend.configure()
        obs = backend.read()
    except BackendError as exc:
        sys.stderr.write(f"{prog}: error: {exc}\n")
        return EXIT_BAD_INPUT
    finally:
        if backend is not None:
            backend.close()
    gaps = ", ".join(f"{f.gap_m * 1000:.2f}" for f in obs.feet)
    modes = ", ".join(f.magnet_mode.value for f in obs.feet)
    sys.stdout.write(
        f"link ok: arrays {modes}; gaps {gaps} mm; {len(obs.joint_pos_rad)} servos answered\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
