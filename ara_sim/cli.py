"""The `ara-sim` command line: one sub-command per module in `ara_sim.commands`.

Every command exits 0 on success; on bad input it prints one line to stderr and exits 2, never a
traceback. With `--json` a command prints exactly one JSON object on stdout. Set
`ARA_SIM_DEBUG=1` to see the traceback of an unexpected internal error.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
from typing import Any

from perception.errors import AraError

# Sub-commands, each a module `ara_sim.commands.<name>` with `register(subparsers)`.
COMMANDS = (
    "scenarios",
    "scene",
    "run",
    "batch",
    "perceive",
    "route",
    "bench",
    "report",
    "link-check",
)

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 1


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ara-sim",
        description="MuJoCo digital twin of the ARA steel-bridge inspection robot.",
        epilog="Run 'ara-sim COMMAND --help' for a command's options.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"ara_sim.commands.{name.replace('-', '_')}")
        except ModuleNotFoundError as exc:
            if exc.name == f"ara_sim.commands.{name.replace('-', '_')}":
                continue  # command not built yet
            raise
        module.register(sub)
    return parser


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout (numpy scalars and arrays allowed). JSON has no NaN or
    infinity: a non-finite number is printed as null, so the output always parses."""
    sys.stdout.write(json.dumps(_finite(obj), allow_nan=False) + "\n")
    sys.stdout.flush()


def _finite(value: Any) -> Any:
    import numpy as np

    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.ndarray):
        return _finite(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except AraError as exc:
        sys.stderr.write(f"ara-sim {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write(f"ara-sim {args.command}: interrupted\n")
        return 130
    except Exception as exc:  # an internal bug: still one line unless debugging
        if os.environ.get("ARA_SIM_DEBUG"):
            raise
        sys.stderr.write(
            f"ara-sim {args.command}: internal error: {type(exc).__name__}: {exc} "
            "(set ARA_SIM_DEBUG=1 for the traceback)\n"
        )
        return EXIT_INTERNAL
    return int(result or 0)


if __name__ == "__main__":
    raise SystemExit(main())
