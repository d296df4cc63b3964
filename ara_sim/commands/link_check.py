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
    from controllers.serial_check import add_arguments

    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from controllers.serial_check import check

    return check(args, prog="ara-sim link-check")
