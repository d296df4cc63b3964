"""`ara-sim bench NAME`: run one benchmark (or all) and print its figures."""

from __future__ import annotations

import argparse
import importlib
import sys

from ara_sim import ConfigError
from ara_sim.bench import BENCHES


def available() -> list[str]:
    found = []
    for name in BENCHES:
        try:
            importlib.import_module(f"ara_sim.bench.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"ara_sim.bench.{name}":
                continue
            raise
        found.append(name)
    return found


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        help="run benchmarks (each reports ratios against a peer or limit)",
        description="Run a benchmark and print its figures. 'all' runs every benchmark.",
    )
    p.add_argument("name", metavar="NAME", help=f"one of: {', '.join(BENCHES)}, all")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (smoke run)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ara_sim.cli import print_json

    names = available()
    if args.name == "all":
        selected = names
    elif args.name in BENCHES and args.name in names:
        selected = [args.name]
    elif args.name in BENCHES:
        raise ConfigError(
            f"benchmark {args.name!r} is not built yet (available: {', '.join(names)})"
        )
    else:
        raise ConfigError(
            f"unknown benchmark {args.name!r} (choose from {', '.join(BENCHES)}, all)"
        )
    results = {}
    for name in selected:
        module = importlib.import_module(f"ara_sim.bench.{name}")
        results[name] = module.run(quick=args.quick)
    out = results[selected[0]] if len(selected) == 1 and args.name != "all" else results
    if args.json:
        print_json(out)
    else:
        for name, figures in results.items():
            sys.stdout.write(f"[{name}]\n")
            for key, value in figures.items():
                sys.stdout.write(f"  {key}: {value}\n")
    return 0
