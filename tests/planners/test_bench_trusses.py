"""The synthetic bridge trusses of `ara-sim bench route`: size, connectivity, exact route."""

from __future__ import annotations

import networkx as nx
import pytest

from ara_sim.bench.route import truss
from planners.route import inspection_route
from tests.planners.walks import check_walk


@pytest.mark.parametrize("members", [120, 1_000, 10_000])
def test_truss_size_and_connectivity(members):
    rows = truss(members, seed=members)
    assert abs(len(rows) - members) <= 12
    g = nx.MultiGraph()
    g.add_weighted_edges_from(rows)
    assert nx.is_connected(g)
    assert all(w > 0 for *_, w in rows)


def test_truss_route_matches_peer():
    rows = truss(240, seed=1)
    ours = inspection_route(rows, rows[0][0], rows[-1][1])
    peer = inspection_route(rows, rows[0][0], rows[-1][1], method="closure")
    check_walk(rows, ours, rows[0][0], rows[-1][1])
    assert ours.length == pytest.approx(peer.length, rel=1e-6)
