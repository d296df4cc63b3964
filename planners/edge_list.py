"""The member list the route planner works on: validated edges from a graph, tuples or a CSV.

Not a thesis algorithm: the input side of Algorithm 5. Members are undirected edges between node
ids with a positive, finite length in metres (or any consistent unit) and a `required` flag
(members that must be walked; the others may be used to move between them). Parallel members
are kept apart (a multigraph); self-loops, non-finite, zero and negative lengths are rejected with
a `GraphError` naming the member.

CSV layout (that of common postman data sets): a header naming `node1`, `node2` and a weight
column `length` or `distance`, optionally `required` (0/1, true/false); other columns are ignored.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import numpy as np

from planners.errors import GraphError

_TRUE = {"1", "true", "yes", "y", "t"}
_FALSE = {"0", "false", "no", "n", "f"}


@dataclass(frozen=True)
class EdgeList:
    """Members of a (multi)graph as arrays; `nodes[u[k]]` and `nodes[v[k]]` are member k's ends.

    u, v: shape (m,) node indices; length: shape (m,) positive lengths; required: shape (m,) bool.
    """

    nodes: tuple[Hashable, ...]
    u: np.ndarray
    v: np.ndarray
    length: np.ndarray
    required: np.ndarray

    @property
    def num_nodes(self) -> int:
        return len(self.nodes)

    @property
    def num_members(self) -> int:
        return int(self.u.shape[0])

    def index(self) -> dict[Hashable, int]:
        """Node id -> node index."""
        return {n: i for i, n in enumerate(self.nodes)}

    def to_networkx(self) -> nx.MultiGraph:
        """A MultiGraph with edge keys = member indices and attributes `length`, `required`."""
        g = nx.MultiGraph()
        g.add_nodes_from(self.nodes)
        for k in range(self.num_members):
            g.add_edge(
                self.nodes[self.u[k]],
                self.nodes[self.v[k]],
                key=k,
                length=float(self.length[k]),
                required=bool(self.required[k]),
            )
        return g


def edge_list(graph_or_edges: object, required: object = None) -> EdgeList:
    """Validate members from a networkx graph, an object with a `.graph`, an `EdgeList` or
    (u, v, length[, required]) tuples.

    `required`: None keeps each member's own flag (default True); otherwise a boolean sequence
    with one entry per member in input order, or an iterable of (u, v) node pairs (every member
    between such a pair is required, the rest are not).
    """
    if isinstance(graph_or_edges, EdgeList):
        if required is None:
            return graph_or_edges
        e = graph_or_edges
        return EdgeList(
            e.nodes, e.u, e.v, e.length, _required_mask(required, e.nodes, e.index(), e.u, e.v)
        )
    a_ids, b_ids, weights, flags = _columns(graph_or_edges)
    if not a_ids:
        raise GraphError("graph has no members")

    def where(k: int) -> str:
        return f"member {k} ({a_ids[k]!r}, {b_ids[k]!r})"

    loops = [k for k, (a, b) in enumerate(zip(a_ids, b_ids, strict=True)) if a == b]
    if loops:
        raise GraphError(f"{where(loops[0])}: self-loop is not a member between two nodes")
    try:
        length = np.asarray(weights, dtype=float)
    except (TypeError, ValueError):
        k = next(k for k, w in enumerate(weights) if not _is_number(w))
        raise GraphError(f"{where(k)}: length {weights[k]!r} is not a number") from None
    bad = np.flatnonzero(~np.isfinite(length) | (length <= 0.0))
    if bad.size:
        k = int(bad[0])
        raise GraphError(f"{where(k)}: length {weights[k]!r} must be positive and finite")
    index = dict.fromkeys(x for pair in zip(a_ids, b_ids, strict=True) for x in pair)
    for i, node in enumerate(index):
        index[node] = i
    u = np.fromiter((index[a] for a in a_ids), np.int64, len(a_ids))
    v = np.fromiter((index[b] for b in b_ids), np.int64, len(b_ids))
    nodes = tuple(index)
    mask = (
        np.asarray(flags, bool)
        if required is None
        else _required_mask(required, nodes, index, u, v)
    )
    return EdgeList(nodes, u, v, length, mask)


def _is_number(w: object) -> bool:
    try:
        float(w)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False
    return True


def _required_mask(
    required: object, nodes: tuple, index: dict, u: np.ndarray, v: np.ndarray
) -> np.ndarray:
    items = list(required)  # type: ignore[call-overload]
    if len(items) == len(u) and all(isinstance(x, bool | np.bool_) for x in items):
        return np.asarray(items, bool)
    pairs = set()
    for item in items:
        if not (isinstance(item, Sequence) and len(item) == 2):
            raise GraphError(
                f"required: expected (u, v) node pairs or one bool per member, got {item!r}"
            )
        a, b = item
        if a not in index or b not in index:
            raise GraphError(f"required member ({a!r}, {b!r}) is not in the graph")
        pairs.add(frozenset((index[a], index[b])))
    return np.array([frozenset((int(a), int(b))) in pairs for a, b in zip(u, v, strict=True)])


def _columns(source: object) -> tuple[tuple, tuple, tuple, tuple]:
    """(first ends, second ends, lengths, required flags) of the members of `source`."""
    graph = getattr(source, "graph", None)
    if isinstance(graph, nx.Graph):
        source = graph
    if isinstance(source, nx.Graph):
        return tuple(zip(*_graph_rows(source), strict=True)) or ((), (), (), ())
    if isinstance(source, str | bytes | Path) or not isinstance(source, Iterable):
        raise GraphError(
            f"expected a networkx graph or (u, v, length) tuples, got {type(source).__name__}"
        )
    rows = source if isinstance(source, list | tuple) else list(source)
    if not rows:
        return (), (), (), ()
    sizes = {len(r) if isinstance(r, tuple | list | Sequence) else -1 for r in rows}
    if not sizes <= {3, 4}:
        k = next(
            k
            for k, r in enumerate(rows)
            if not isinstance(r, tuple | list | Sequence) or len(r) not in (3, 4)
        )
        raise GraphError(f"member {k}: expected (u, v, length[, required]), got {rows[k]!r}")
    if sizes == {3}:
        a_ids, b_ids, weights = zip(*rows, strict=True)
        return a_ids, b_ids, weights, (True,) * len(rows)
    return (
        tuple(r[0] for r in rows),
        tuple(r[1] for r in rows),
        tuple(r[2] for r in rows),
        tuple(bool(r[3]) if len(r) == 4 else True for r in rows),
    )


def _graph_rows(g: nx.Graph) -> Iterable[tuple[Hashable, Hashable, object, bool]]:
    data = (
        g.edges(keys=True, data=True)
        if g.is_multigraph()
        else ((a, b, None, d) for a, b, d in g.edges(data=True))
    )
    for a, b, key, d in data:
        w = d.get("length", d.get("weight"))
        if w is None:
            where = f"member ({a!r}, {b!r}" + (f", key {key!r})" if key is not None else ")")
            raise GraphError(f"{where}: no 'length' attribute")
        yield a, b, w, bool(d.get("required", True))


def read_csv(path: str | Path) -> EdgeList:
    """Read members from a CSV file (see the module docstring); raise GraphError on bad input."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise GraphError(f"{path}: cannot read: {exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise GraphError(f"{path}: empty file (expected a header node1,node2,length)")
    try:
        table = list(csv.reader(lines, strict=True))
    except csv.Error as exc:
        raise GraphError(f"{path}: malformed CSV: {exc}") from None
    header = [h.strip().lower() for h in table[0]]
    weight = "length" if "length" in header else "distance" if "distance" in header else None
    missing = [c for c in ("node1", "node2") if c not in header] + (
        [] if weight else ["length or distance"]
    )
    if missing:
        raise GraphError(
            f"{path}: header lacks column(s) {', '.join(missing)} "
            f"(found: {', '.join(header) or 'nothing'})"
        )
    col = {name: header.index(name) for name in ("node1", "node2", weight)}
    req_col = header.index("required") if "required" in header else None
    rows = []
    for line_no, fields in enumerate(table[1:], start=2):
        if len(fields) != len(header):
            raise GraphError(f"{path}:{line_no}: {len(fields)} fields, header has {len(header)}")
        a, b = fields[col["node1"]].strip(), fields[col["node2"]].strip()
        if not a or not b:
            raise GraphError(f"{path}:{line_no}: empty node name")
        raw = fields[col[weight]].strip()
        try:
            w = float(raw)
        except ValueError:
            raise GraphError(f"{path}:{line_no}: {weight} {raw!r} is not a number") from None
        if a == b:
            raise GraphError(f"{path}:{line_no}: self-loop at node {a!r}")
        if not math.isfinite(w) or w <= 0.0:
            raise GraphError(f"{path}:{line_no}: {weight} {raw!r} must be positive and finite")
        req = True
        if req_col is not None:
            flag = fields[req_col].strip().lower()
            if flag not in _TRUE | _FALSE:
                raise GraphError(f"{path}:{line_no}: required {fields[req_col]!r} is not 0 or 1")
            req = flag in _TRUE
        rows.append((a, b, w, req))
    if not rows:
        raise GraphError(f"{path}: header only, no members")
    try:
        return edge_list(rows)
    except GraphError as exc:
        raise GraphError(f"{path}: {exc}") from None
