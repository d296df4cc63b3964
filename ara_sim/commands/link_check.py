"""`ara-sim link-check`: open the real robot's Arduino and servo ports and report the link."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "link-check",
        help="open the robot's serial ports and report the link",
        description="Configure the real-robot backend (Arduino handshake, servos 1-6), read one "
        "observation and print one line; exit 2 with one line on a bad port.",
    )
    p.add_argument("--arduino", default="/dev/ttyACM0", help="Arduino port or URL")
    p.add_argument("--dynamixel", default="/dev/ttyUSB0", help="Dynamixel bus port")
    p.add_argument("--baud", type=int, default=1_000_000, help="Arduino baud rate")
    p.add_argument("--connect-timeout", type=float, default=1.0, help="seconds")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from controllers.serial_check import main

    return main(
        [
            "--arduino",
            args.arduino,
            "--dynamixel",
            args.dynamixel,
            "--baud",
            str(args.baud),
            "--connect-timeout",
            str(args.connect_timeout),
        ]
    )
