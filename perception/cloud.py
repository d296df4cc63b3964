"""Point clouds that carry their frame: validation, I/O, pass-through, voxel grid, Eq. 3.3.

The preprocessing of thesis section 3.1 ("pass-through filtering, downsampling") and the
camera-to-base transform of Eq. 3.3, applied to the whole cloud rather than to its centroid
only. Departures from the thesis: none in the maths; points that are NaN or infinite (a depth
camera's missing returns) are dropped when a cloud is built with `drop_invalid=True` and rejected
otherwise, so no later stage ever sees them.

Files: `.npy` (N x 3 float array), `.ply` (ASCII or binary, through plyfile) and `.pcd` (ASCII,
binary or binary_compressed, through pypcd4, as PCL and an Xtion recording write them). Any
unreadable, truncated or malformed file raises `CloudFileError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import InputError

FRAMES = ("camera", "robot")


class CloudFileError(InputError):
    """A point-cloud file is missing, truncated, of an unknown format or holds no x, y, z."""


@dataclass(frozen=True)
class PointCloud:
    """Points (N, 3) in metres in one frame: "camera" (optical: x right, y down, z forward) or
    "robot" (base frame: z up, z = 0 on the surface the robot stands on)."""

    points: np.ndarray
    frame: str = "camera"

    def __post_init__(self) -> None:
        if self.frame not in FRAMES:
            raise InputError(f"unknown frame {self.frame!r} (choose from {', '.join(FRAMES)})")
        pts = self.points
        if not (
            isinstance(pts, np.ndarray)
            and pts.dtype == np.float64
            and pts.ndim == 2
            and pts.shape[1] == 3
        ):
            pts = as_points(pts)
        if not np.isfinite(pts).all():
            raise InputError("cloud holds NaN or infinite points (build it with from_array)")
        if pts is self.points:
            pts = pts.copy()  # the caller's array (or a view of one) stays theirs
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)

    @classmethod
    def from_array(cls, points: np.ndarray, frame: str = "camera") -> PointCloud:
        """A cloud from any (N, 3) array, dropping rows that hold NaN or infinite values."""
        pts = as_points(points)
        if not np.isfinite(pts).all():
            pts = pts[np.isfinite(pts).all(axis=1)]
        return _trusted(pts, frame)

    def __len__(self) -> int:
        return int(self.points.shape[0])


def _trusted(points: np.ndarray, frame: str) -> PointCloud:
    """A cloud from an array this module made and checked: finite float64 (N, 3), owned."""
    if frame not in FRAMES:
        raise InputError(f"unknown frame {frame!r} (choose from {', '.join(FRAMES)})")
    cloud = object.__new__(PointCloud)
    points.setflags(write=False)
    object.__setattr__(cloud, "points", points)
    object.__setattr__(cloud, "frame", frame)
    return cloud


def as_points(points: np.ndarray) -> np.ndarray:
    """`points` as a new (N, 3) float64 array; raise InputError on any other shape or type."""
    try:
        pts = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"points are not numeric: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"points must have shape (N, 3), got {pts.shape}")
    return pts


def pass_through(
    cloud: PointCloud, axis: int = 2, low: float = 0.5, high: float = 0.72
) -> PointCloud:
    """Keep points with `low` <= coordinate `axis` <= `high` [m] (the lab's 0.5-0.72 m depth)."""
    if axis not in (0, 1, 2) or not low <= high:
        raise InputError(f"pass-through needs axis 0..2, low <= high; got {axis}, {low}, {high}")
    c = cloud.points[:, axis]
    return _trusted(cloud.points[(c >= low) & (c <= high)], cloud.frame)


def voxel_downsample(cloud: PointCloud, voxel_m: float = 0.005) -> PointCloud:
    """One point per occupied voxel of edge `voxel_m` [m]: the centroid of the points inside."""
    if not voxel_m > 0 or not np.isfinite(voxel_m):
        raise InputError(f"voxel size must be a positive number of metres, got {voxel_m}")
    if len(cloud) == 0:
        return cloud
    pts = cloud.points
    # the bounds column by column: numpy reduces an (N, 3) array along axis 0 several times
    # slower than each of its columns, and this runs on every frame
    lo = np.array([pts[:, k].min() for k in range(3)])
    hi = np.array([pts[:, k].max() for k in range(3)])
    span = hi - lo
    reach = np.maximum(np.abs(lo), np.abs(hi))
    if not (np.all(span / voxel_m < 2.0**40) and np.all(reach / voxel_m < 2.0**60)):
        # the voxel indices would not fit an int64 (or the grid would be absurd)
        raise InputError(f"cloud too large for {voxel_m} m voxels (spans {span.max():.3g} m)")
    ijk = np.floor(pts / voxel_m).astype(np.int64)
    # floor(p / v) never decreases as p grows, so the bounds' cells are the indices' extremes
    first = np.floor(lo / voxel_m).astype(np.int64)
    dims = np.floor(hi / voxel_m).astype(np.int64) - first + 1
    cells = float(dims[0]) * float(dims[1]) * float(dims[2])
    if cells >= 2.0**62:
        raise InputError(f"cloud too large for {voxel_m} m voxels")
    key = ((ijk[:, 0] - first[0]) * dims[1] + (ijk[:, 1] - first[1])) * dims[2] + (
        ijk[:, 2] - first[2]
    )
    if cells <= max(4 * len(key), 1 << 20):  # a dense grid: no sort needed
        counts = np.bincount(key, minlength=int(cells))
        occupied = np.flatnonzero(counts)
        slot = np.zeros(int(cells), dtype=np.int64)
        slot[occupied] = np.arange(occupied.size)
        inverse, counts = slot[key], counts[occupied]
    else:
        _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    sums = np.stack(
        [np.bincount(inverse, weights=pts[:, k], minlength=counts.size) for k in range(3)],
        axis=1,
    )
    return _trusted(sums / counts[:, None], cloud.frame)


def check_transform(transform: np.ndarray) -> np.ndarray:
    """`transform` as a 4 x 4 rigid transform; raise InputError if it is not one."""
    T = np.asarray(transform, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise InputError(f"transform must be a finite 4 x 4 matrix, got shape {T.shape}")
    R = T[:3, :3]
    if (
        not np.allclose(R @ R.T, np.eye(3), atol=1e-6)
        or np.linalg.det(R) <= 0
        or not np.allclose(T[3], [0, 0, 0, 1])
    ):
        raise InputError(
            "transform is not rigid (rotation not orthonormal, a mirror, or bad last row)"
        )
    return T


def to_robot(cloud: PointCloud, camera_to_base: np.ndarray) -> PointCloud:
    """Eq. 3.3 for every point: P_rb = T_{rb,c} P_c, with T the 4 x 4 camera-to-base transform."""
    if cloud.frame != "camera":
        raise InputError(f"to_robot needs a camera-frame cloud, got frame {cloud.frame!r}")
    T = check_transform(camera_to_base)
    return _trusted(cloud.points @ T[:3, :3].T + T[:3, 3], "robot")


def load_cloud(path: str | Path, frame: str = "camera") -> PointCloud:
    """Read `.npy`, `.ply` or `.pcd`; NaN rows (no return) are dropped; the frame is as given."""
    p = Path(path)
    if p.is_dir():
        raise CloudFileError(f"cannot read {p}: a directory, not a cloud file")
    if not p.is_file():
        raise CloudFileError(f"cannot read {p}: no such file")
    suffix = p.suffix.lower()
    readers = {".npy": _read_npy, ".ply": _read_ply, ".pcd": _read_pcd}
    if suffix not in readers:
        raise CloudFileError(f"cannot read {p}: unknown cloud format {suffix!r} (.npy, .ply, .pcd)")
    try:
        pts = readers[suffix](p)
    except CloudFileError:
        raise
    except Exception as exc:  # the libraries raise many types on truncated or garbage input
        detail = " ".join(str(exc).split())  # one line, whatever the library said
        if len(detail) > 160:
            detail = detail[:157] + "..."
        raise CloudFileError(f"cannot read {p}: {type(exc).__name__}: {detail}") from None
    try:
        return PointCloud.from_array(pts, frame)
    except InputError as exc:
        raise CloudFileError(f"cannot read {p}: {exc}") from None


def save_cloud(cloud: PointCloud, path: str | Path, binary: bool = True) -> Path:
    """Write `cloud` as `.npy`, `.ply` or `.pcd` (binary unless `binary=False`)."""
    p = Path(path)
    suffix = p.suffix.lower()
    pts = np.ascontiguousarray(cloud.points)
    if suffix == ".npy":
        with p.open("wb") as fh:
            np.save(fh, pts)
    elif suffix == ".ply":
        from plyfile import PlyData, PlyElement

        vertex = np.empty(len(pts), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
        vertex["x"], vertex["y"], vertex["z"] = pts.T
        PlyData([PlyElement.describe(vertex, "vertex")], text=not binary).write(str(p))
    elif suffix == ".pcd":
        from pypcd4 import Encoding
        from pypcd4 import PointCloud as PcdCloud

        pcd = PcdCloud.from_points(pts, ("x", "y", "z"), (np.float64, np.float64, np.float64))
        pcd.save(str(p), encoding=Encoding.BINARY if binary else Encoding.ASCII)
    else:
        raise CloudFileError(f"cannot write {p}: unknown format {suffix!r} (.npy, .ply, .pcd)")
    return p


def _read_npy(p: Path) -> np.ndarray:
    arr = np.load(p, allow_pickle=False)
    if arr.dtype.names:
        arr = _xyz_from_struct(arr, arr.dtype.names)
    return arr


def _read_ply(p: Path) -> np.ndarray:
    from plyfile import PlyData

    data = PlyData.read(str(p))
    if "vertex" not in data:
        raise CloudFileError(f"cannot read {p}: PLY file has no vertex element")
    v = data["vertex"].data
    return _xyz_from_struct(v, v.dtype.names)


def _read_pcd(p: Path) -> np.ndarray:
    from pypcd4 import PointCloud as PcdCloud

    pcd = PcdCloud.from_path(p)
    names = tuple(pcd.fields)
    if not {"x", "y", "z"} <= set(names):
        raise CloudFileError(f"cannot read {p}: PCD fields {names} lack x, y, z")
    return pcd.numpy(("x", "y", "z"))


def _xyz_from_struct(arr: np.ndarray, names: tuple[str, ...] | None) -> np.ndarray:
    if not names or not {"x", "y", "z"} <= set(names):
        raise CloudFileError(f"structured cloud fields {names} lack x, y, z")
    return np.stack([np.asarray(arr[k], dtype=np.float64) for k in ("x", "y", "z")], axis=1)


MAX_RASTER_CELLS = 40_000_000  # 200 m x 200 m at 3 cm, 63 m x 63 m at 1 cm


def raster_shape(extent_cells, cell_m: float) -> tuple[int, ...]:
    """A raster's shape from its extent in cells, refused (InputError) when it has more than
    `MAX_RASTER_CELLS`: a cloud in millimetres taken for metres would ask for gigabytes."""
    shape = tuple(int(k) for k in extent_cells)
    cells = float(np.prod(np.asarray(shape, dtype=np.float64)))
    if cells > MAX_RASTER_CELLS:
        span = " x ".join(f"{k * cell_m:.4g}" for k in shape)
        raise InputError(
            f"the cloud spans {span} m: too large for a {cell_m:.3g} m raster "
            f"({cells:.3g} cells, at most {MAX_RASTER_CELLS:.3g}; coordinates in mm, not m?)"
        )
    return shape
