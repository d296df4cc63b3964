"""`ara-sim route EDGES.csv --start A --end B`: the fixed-endpoint inspection route of a CSV."""

from __future__ import annotations

import argparse
import sys

from planners.edge_list import read_csv
from planners.route import METHODS, inspection_route


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "route",
        help="shortest walk over every member of an edge list, fixed start and end",
        description="Shortest walk from START to END that walks every (required) member at "
        "least once (Algorithm 5, exact by default). The CSV header names node1, node2 and "
        "length or distance, optionally required (0/1); other columns are ignored.",
    )
    p.add_argument("edges", metavar="EDGES.csv", help="edge list (node1,node2,length[,required])")
    p.add_argument("--start", required=True, help="start node id")
    p.add_argument("--end", required=True, help="end node id (= start for a closed tour)")
    p.add_argument(
        "--method",
        choices=METHODS,
        default="exact",
        help="exact (default), thesis (the thesis's greedy cases), closure (networkx)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ara_sim.cli import print_json

    edges = read_csv(args.edges)
    result = inspection_route(edges, args.start, args.end, method=args.method)
    out = {
        "length": result.length,
        "required_length": result.required_length,
        "deadhead_length": result.deadhead_length,
        "route": list(result.order),
        "steps": [[s.u, s.v, s.deadhead] for s in result.steps],
        "members": edges.num_members,
        "nodes": edges.num_nodes,
        "method": result.method,
        "exact": result.exact,
    }
    if args.json:
        print_json(out)
    else:
        sys.stdout.write(
            f"length {result.length:.6g} (required {result.required_length:.6g}, deadhead "
            f"{result.deadhead_length:.6g}) over {len(result.steps)} steps\n"
            f"route: {' '.join(map(str, result.order))}\n"
        )
    return 0
