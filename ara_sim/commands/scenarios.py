"""`ara-sim scenarios`: list the scenarios, one line each."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scenarios",
        help="list the headless scenarios",
        description="List every scenario 'ara-sim run' accepts, one line each.",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ara_sim.cli import print_json
    from ara_sim.scenarios import all_scenarios

    scenarios = all_scenarios()
    if args.json:
        print_json(
            {"scenarios": [{"name": s.name, "summary": s.summary} for s in scenarios.values()]}
        )
    else:
        width = max(len(n) for n in scenarios)
        for s in scenarios.values():
            sys.stdout.write(f"{s.name:<{width}}  {s.summary}\n")
    return 0
