"""`ara-sim perceive CLOUD`: the perception stack and navigation graph on a recorded cloud.

Reads `.npy`, `.ply` or `.pcd`; runs the switching decision (planes, Algorithm 1 boundary,
Algorithm 2 foot area and pose, height check, S), Algorithm 3 segmentation of the steel plane,
and, with the planners, the structure graph (Algorithm 4) and the fixed-endpoint inspection
route (Algorithm 5). A camera-frame cloud is taken to the robot frame with `--camera-to-base`
(default: a level camera at the base origin looking along the base's x axis).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

from perception.area import FOOT_W_L_M
from perception.cloud import PointCloud, check_transform, load_cloud, to_robot
from perception.errors import AraError, InputError
from perception.segmentation import MODES
from perception.structure import segment_structure
from perception.switching import SwitchConfig, decide_from_camera, switching_decision

# optical frame (x right, y down, z forward) to base frame (x forward, y left, z up)
LEVEL_CAMERA = np.array([[0.0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]])


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "perceive",
        help="perception + navigation on a recorded cloud (.ply, .pcd, .npy)",
        description="Plane detection, switching decision S (Eq. 3.1), Algorithm 3 segmentation "
        "and, where the planners can, the structure graph and inspection route of one cloud. "
        "For a robot-frame cloud, S is decided on the surface just ahead (0.2-1.2 m forward, "
        "within 0.6 m sideways, as the camera's depth window sees it); segmentation, graph and "
        "route use the whole cloud.",
    )
    p.add_argument("cloud", metavar="CLOUD", help="point cloud file (.npy N x 3, .ply, .pcd)")
    p.add_argument(
        "--frame",
        choices=("robot", "camera"),
        default="robot",
        help="frame of the points (robot: z up, z = 0 under the robot)",
    )
    p.add_argument(
        "--camera-to-base",
        metavar="T",
        help="4 x 4 camera-to-base transform (.npy, or text with 16 numbers)",
    )
    p.add_argument(
        "--foot",
        nargs=2,
        type=float,
        metavar=("W", "L"),
        default=FOOT_W_L_M,
        help=f"foot width and length [m] (default {FOOT_W_L_M[0]} {FOOT_W_L_M[1]})",
    )
    p.add_argument("--mode", choices=MODES, default="improved", help="segmentation mode")
    p.add_argument("--seed", type=int, default=0, help="seed of RANSAC and segmentation")
    p.add_argument("--start", type=int, help="route start node (default: nearest the robot)")
    p.add_argument("--end", type=int, help="route end node (default: farthest from the robot)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def _transform(path: str | None) -> np.ndarray:
    if path is None:
        return LEVEL_CAMERA
    p = Path(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # loadtxt warns of an empty file; we say it below
            T = np.load(p) if p.suffix == ".npy" else np.loadtxt(p)
        if np.size(T) != 16:
            raise ValueError(f"{np.size(T)} numbers, not the 16 of a 4 x 4 matrix")
        T = np.asarray(T, dtype=np.float64).reshape(4, 4)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"cannot read transform {p}: {exc}") from None
    return check_transform(T)


MAX_FOOT_M = 2.0  # a foot larger than this is a typo (mm for m)
SWITCH_WINDOW_M = (0.2, 1.2, 0.6)  # x from, x to, |y| up to, in the robot frame


def run(args: argparse.Namespace) -> int:
    from ara_sim.cli import print_json

    w, l = args.foot
    if not (0 < w <= MAX_FOOT_M and 0 < l <= MAX_FOOT_M):
        raise InputError(f"--foot needs two lengths in (0, {MAX_FOOT_M}] m, got {w} {l}")
    if args.seed < 0:
        raise InputError(f"--seed must be non-negative, got {args.seed}")
    cloud = load_cloud(args.cloud, frame=args.frame)
    if len(cloud) < 3:
        raise InputError(f"{args.cloud}: {len(cloud)} finite points (at least 3 needed)")
    centred = cloud.points - cloud.points.mean(axis=0)
    if np.linalg.matrix_rank(centred, tol=1e-9) < 2:
        raise InputError(f"{args.cloud}: the points are collinear")
    config = SwitchConfig(seed=args.seed)
    if args.frame == "camera":
        T = _transform(args.camera_to_base)
        decision = decide_from_camera(cloud.points, T, (w, l), config)
        robot = to_robot(cloud, T)
    else:
        if args.camera_to_base is not None:
            raise InputError("--camera-to-base applies to --frame camera only")
        robot = cloud
        # S is about the surface just ahead (the camera's 0.5-0.72 m depth window): a whole
        # structure map is cropped to that window for the switching decision
        p = robot.points
        ahead = (
            (p[:, 0] >= SWITCH_WINDOW_M[0])
            & (p[:, 0] <= SWITCH_WINDOW_M[1])
            & (np.abs(p[:, 1]) <= SWITCH_WINDOW_M[2])
        )
        decision = switching_decision(PointCloud(p[ahead], "robot"), (w, l), config)
    out = {
        "cloud": str(args.cloud),
        "frame": args.frame,
        "n_points": len(cloud),
        "planes": [
            {
                "normal": p.normal.tolist(),
                "offset": p.offset_m,
                "inliers": p.n_inliers,
                "centroid": p.centroid.tolist(),
                "rms_m": p.rms_m,
            }
            for p in decision.planes
        ],
        "switch": decision.to_dict(),
    }
    seg, outline, seg_reason = _segmentation(robot, args, config)
    out["segmentation"] = (
        seg.to_dict()
        if seg is not None
        else {"clusters": [], "bars": [], "cross_areas": [], "reason": seg_reason}
    )
    if seg is not None:
        out.update(_navigation(seg, outline, args))
    if args.json:
        print_json(out)
    else:
        sw = out["switch"]
        sys.stdout.write(
            f"{args.cloud}: {len(out['planes'])} plane(s); S = {sw['S']} "
            f"(plane {sw['plane_available']}, area {sw['area_available']}, "
            f"height {sw['height_ok']}){'; ' + sw['reason'] if sw['reason'] else ''}\n"
            f"segmentation: {len(out['segmentation']['bars'])} bars, "
            f"{len(out['segmentation']['cross_areas'])} cross areas\n"
        )
        if "route" in out and out["route"] is not None:
            sys.stdout.write(
                f"route: {out['route']['length']:.3f} m over {len(out['route']['order'])} nodes\n"
            )
    return 0


def _segmentation(robot: PointCloud, args, config: SwitchConfig):
    """Algorithm 3 on the steel plane at base height (else the largest plane) of the cloud."""
    return segment_structure(robot, mode=args.mode, seed=args.seed, config=config)[:3]


def _navigation(seg, outline, args) -> dict:
    """Graph and route keys, when the planners are there and the structure makes a graph."""
    try:
        from planners.graph import build_graph
        from planners.route import inspection_route
    except ImportError:
        return {}
    try:
        graph = build_graph(seg.clusters, outline)
    except AraError as exc:
        if args.start is not None or args.end is not None:
            raise InputError(f"no structure graph for --start/--end: {exc}") from None
        return {"graph": None, "route": None, "navigation_reason": str(exc)}
    ids = {n["id"] for n in graph.to_dict()["nodes"]}
    for name, node in (("--start", args.start), ("--end", args.end)):
        if node is not None and node not in ids:
            raise InputError(f"{name} {node} is not a node of the graph ({len(ids)} nodes)")
    start = args.start if args.start is not None else graph.nearest_node(np.zeros(2))
    end = args.end if args.end is not None else graph.farthest_node(np.zeros(2))
    try:
        route = inspection_route(graph, start, end)
    except AraError as exc:
        return {"graph": graph.to_dict(), "route": None, "navigation_reason": str(exc)}
    return {
        "graph": graph.to_dict(),
        "route": {"length": route.length, "order": list(route.order), "start": start, "end": end},
    }
