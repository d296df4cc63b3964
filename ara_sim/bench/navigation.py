"""`ara-sim bench navigation`: one perception-to-route frame, RRT per member, free-space accuracy.

Frame: a structure cloud of a flat-bar scene (a jittered 2.5 cm grid over the steel with 3 mm
noise, as the down-sampled cloud perception hands on) goes through segmentation (perception's
Algorithm 3), its outline, the structure graph (Algorithm 4) and the exact route (Algorithm 5)
from the node nearest the robot to the farthest. Limit: 200 ms per frame (goal 100 ms). RRT:
`plan_member` over every true member of the same scenes; limit 50 ms median. Free space: both
modes of Algorithm 6 against exact polygon containment on 100,000 random points per shape.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import shapely
from shapely.geometry import Polygon

from planners.free_space import FreeSpace
from planners.graph import build_graph
from planners.route import inspection_route
from planners.rrt import plan_member
from scenes.flat_bars import SHAPES, layout


def structure_cloud(
    poly: Polygon, rng: np.random.Generator, spacing_m: float = 0.025, noise_m: float = 0.003
) -> np.ndarray:
    """A jittered grid over `poly` with Gaussian noise: (N, 2) [m]."""
    x0, y0, x1, y1 = poly.bounds
    gx, gy = np.meshgrid(np.arange(x0, x1, spacing_m), np.arange(y0, y1, spacing_m))
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    xy = xy + rng.uniform(-0.3, 0.3, xy.shape) * spacing_m
    xy = xy[shapely.contains_xy(poly, xy[:, 0], xy[:, 1])]
    return xy + rng.normal(0.0, noise_m, xy.shape)


def _frame(xy: np.ndarray, robot_xy: np.ndarray, seed: int) -> dict[str, float]:
    from perception.boundary import outline_polygon
    from perception.segmentation import segment

    t0 = time.perf_counter()
    seg = segment(xy, seed=seed)
    t1 = time.perf_counter()
    outline = outline_polygon(xy, cell_m=0.025, close_cells=2)
    t2 = time.perf_counter()
    graph = build_graph(seg, outline)
    t3 = time.perf_counter()
    inspection_route(graph, graph.nearest_node(robot_xy), graph.farthest_node(robot_xy))
    t4 = time.perf_counter()
    return {
        "segmentation": t1 - t0,
        "outline": t2 - t1,
        "graph": t3 - t2,
        "route": t4 - t3,
        "frame": t4 - t0,
    }


def _accuracy(poly: Polygon, regions: list[Polygon], rng: np.random.Generator) -> dict:
    x0, y0, x1, y1 = poly.bounds
    pts = rng.uniform([x0 - 0.1, y0 - 0.1], [x1 + 0.1, y1 + 0.1], size=(100_000, 2))
    exact = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
    far = shapely.distance(poly, shapely.points(pts)) > 0.01
    out = {}
    for mode, fs in (
        ("robust", FreeSpace(poly)),
        ("faithful", FreeSpace(poly, "faithful", regions=regions)),
    ):
        got = fs.contains_points(pts)
        out[mode] = (float(np.mean(got == exact)), int(np.sum(got & far)))
    return out


def run(quick: bool) -> dict:
    seeds = range(2 if quick else 10)
    times: dict[str, list[float]] = {}
    rrt_ms, rrt_ok = [], 0
    acc: dict[str, list[tuple[float, int]]] = {"robust": [], "faithful": []}
    for shape in SHAPES:
        for seed in seeds:
            _, truth = layout(shape, seed)
            poly = Polygon(np.asarray(truth.steel_surfaces[0].outline)[:, :2])
            rng = np.random.default_rng([seed, SHAPES.index(shape)])
            xy = structure_cloud(poly, rng)
            robot = np.asarray(truth.spawn["pos"][:2])
            for key, value in _frame(xy, robot, seed).items():
                times.setdefault(key, []).append(value * 1e3)
            fs = FreeSpace(poly)
            for bar in truth.bars:
                t0 = time.perf_counter()
                path = plan_member(fs, bar.p0, bar.p1)
                rrt_ms.append((time.perf_counter() - t0) * 1e3)
                rrt_ok += path is not None
            if seed == 0:
                regions = [Polygon(b.region) for b in truth.bars]
                regions += [Polygon(c.outline) for c in truth.cross_areas]
                for mode, value in _accuracy(poly, regions, rng).items():
                    acc[mode].append(value)
    frame = statistics.median(times["frame"])
    rrt = statistics.median(rrt_ms)
    return {
        "frame_ms_median": frame,
        "frame_limit_ms": 200.0,
        "frame_goal_ms": 100.0,
        "frame_ratio_to_limit": frame / 200.0,
        "frames": len(times["frame"]),
        **{f"{k}_ms_median": statistics.median(v) for k, v in times.items() if k != "frame"},
        "rrt_ms_median": rrt,
        "rrt_ms_max": max(rrt_ms),
        "rrt_limit_ms": 50.0,
        "rrt_ratio_to_limit": rrt / 50.0,
        "rrt_members": len(rrt_ms),
        "rrt_success_rate": rrt_ok / len(rrt_ms),
        "free_space_accuracy_robust": statistics.mean(a for a, _ in acc["robust"]),
        "free_space_accuracy_faithful": statistics.mean(a for a, _ in acc["faithful"]),
        "free_space_false_inside_over_1cm_robust": sum(n for _, n in acc["robust"]),
        "free_space_false_inside_over_1cm_faithful": sum(n for _, n in acc["faithful"]),
    }
