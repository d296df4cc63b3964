"""`ara-sim run SCENARIO`: one headless scenario run, optionally recorded."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run one headless scenario",
        description="Run one scenario headless and print its outcome. Exit 0 when the run "
        "completed (whatever its success), 2 on bad input.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario name (see 'ara-sim scenarios')")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--record", metavar="F.rrd", help="write a rerun recording to this file")
    add_backend_and_faults(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def add_backend_and_faults(p: argparse.ArgumentParser, scope: str = "") -> None:
    """`--backend` and `--fault`, shared by `run` and `batch` (`scope`: " in every trial")."""
    from ara_sim.scenarios import FAULTS  # light: the scenarios load only when one runs

    p.add_argument(
        "--backend",
        choices=("sim", "serial"),  # ara_sim.backends.BACKENDS, without loading MuJoCo here
        default=None,
        help=f"the in-process twin (sim) or the serial firmware twin{scope} (default: the "
        "scenario's own: sim, serial for link-loss)",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="NAME",
        help=f"inject a fault inside the twin{scope} (repeatable): {', '.join(FAULTS)}; a "
        "scenario that cannot inject one refuses it",
    )


def run(args: argparse.Namespace) -> int:
    from ara_sim import ConfigError
    from ara_sim.cli import print_json
    from ara_sim.outputs import check_writable
    from ara_sim.scenarios import RunOptions, get

    scenario = get(args.scenario)
    if args.seed < 0:
        raise ConfigError(f"--seed must be non-negative, got {args.seed}")
    if args.record:
        if not args.record.endswith(".rrd"):
            raise ConfigError(f"--record expects a .rrd file, got {args.record!r}")
        check_writable(args.record)
    options = RunOptions(
        seed=args.seed, record=args.record, backend=args.backend, faults=tuple(args.fault)
    )
    result = scenario.run(options)
    if args.json:
        print_json(result)
    else:
        verdict = "SUCCESS" if result.get("success") else "FAILURE"
        sys.stdout.write(f"{scenario.name} seed {args.seed}: {verdict}\n")
        for key, value in result.items():
            if key not in ("scenario", "seed", "success"):
                sys.stdout.write(f"  {key}: {value}\n")
    return 0
