"""Typed errors of the navigation planners, all under the project root `AraError`.

`GraphError` covers a graph that cannot be planned on (bad weights, self-loops, unknown nodes,
disconnected parts); `RouteError` a route request that cannot be met; `FreeSpaceError` and
`MotionPlanError` bad outlines and bad pose requests.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from perception.errors import AraError, InputError


class PlannerError(AraError):
    """Root of every error raised by `planners`."""


class GraphError(PlannerError, InputError):
    """The input graph or edge list is malformed (weights, self-loops, missing columns, ...)."""


class DisconnectedGraph(GraphError):
    """The graph has more than one connected component; `components` lists their node sets."""

    def __init__(self, components: Sequence[Iterable[object]]):
        self.components = [sorted(map(str, c)) for c in components]
        parts = []
        for k, nodes in enumerate(self.components):
            shown = ", ".join(nodes[:6]) + (f", ... ({len(nodes)} nodes)" if len(nodes) > 6 else "")
            parts.append(f"component {k + 1}: {{{shown}}}")
        super().__init__(
            f"graph is disconnected into {len(self.components)} components: " + "; ".join(parts)
        )


class RouteError(PlannerError, InputError):
    """A route request cannot be met (start or end not in the graph, unknown method, ...)."""


class FreeSpaceError(PlannerError, InputError):
    """The steel outline given to the free-space check is empty or malformed."""


class MotionPlanError(PlannerError, InputError):
    """A motion-planning request is malformed (pose shape, non-finite numbers, ...)."""
