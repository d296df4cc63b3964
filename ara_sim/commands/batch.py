"""`ara-sim batch SCENARIO --trials N`: seeded trials, success rate with a Wilson 95 % interval."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from ara_sim.commands.run import add_backend_and_faults

    p = sub.add_parser(
        "batch",
        help="run N seeded trials of a scenario (local pool or Ray)",
        description="Run N trials of a scenario, trial i seeded from SeedSequence(SEED) child i, "
        "and print the success rate with its Wilson 95 % interval. With --out, finished trials "
        "are kept and a rerun with the same --out runs only the missing ones.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario name (see 'ara-sim scenarios')")
    p.add_argument("--trials", type=int, required=True, metavar="N", help="number of trials")
    p.add_argument("--workers", type=int, metavar="K", help="parallel workers (default: cores)")
    p.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="local process pool (default) or Ray (extra 'distributed')",
    )
    p.add_argument(
        "--address",
        metavar="ADDR",
        help="Ray cluster address HOST:PORT (default: start Ray on this machine)",
    )
    add_backend_and_faults(p, " in every trial")
    p.add_argument("--out", metavar="DIR", help="write trials.jsonl and summary.json here")
    p.add_argument("--seed", type=int, default=0, help="batch seed S (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ara_sim import ConfigError
    from ara_sim.batch import BatchConfig, run_batch
    from ara_sim.cli import print_json

    if args.address and args.engine != "ray":
        raise ConfigError("--address needs --engine ray")
    config = BatchConfig(
        scenario=args.scenario,
        trials=args.trials,
        seed=args.seed,
        workers=args.workers,
        engine=args.engine,
        address=args.address,
        out=args.out,
        backend=args.backend,
        faults=tuple(args.fault),
    )
    progress = not args.json and sys.stderr.isatty()
    summary, _ = run_batch(config, progress=progress)
    if args.json:
        print_json(summary)
    else:
        sys.stdout.write(
            f"{summary['scenario']}: {summary['successes']}/{summary['trials']} succeeded "
            f"({summary['success_rate']:.1%}, Wilson 95 % [{summary['wilson_low']:.1%}, "
            f"{summary['wilson_high']:.1%}]), falls {summary['falls']}, "
            f"refused {summary['refused']}\n"
        )
        for reason, count in summary["failure_reasons"].items():
            sys.stdout.write(f"  {count} x {reason}\n")
        if summary["failed_seeds"]:
            sys.stdout.write(f"  failed seeds: {summary['failed_seeds']}\n")
    return 0
