"""`ara-sim report DIR -o OUT`: Markdown summary and PNG plots of batch results."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        help="summarise batch results as Markdown with plots",
        description="Read every trials.jsonl under DIR (batch --out directories) and write "
        "OUT/report.md with PNG plots: success rate with Wilson 95 % intervals per scenario, "
        "failure reasons, jump durations and perception/IK timings when present.",
    )
    p.add_argument("directory", metavar="DIR", help="a batch --out directory, or one holding them")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output directory")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ara_sim.cli import print_json
    from ara_sim.report import build_report

    path, files = build_report(args.directory, args.out)
    if args.json:
        print_json({"report": str(path), "plots": files})
    else:
        sys.stdout.write(f"wrote {path} ({len(files)} plots)\n")
    return 0
