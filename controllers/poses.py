"""Pose arithmetic on (4, 4) homogeneous transforms for the inch-worm jump: interpolation
along the geodesic, a pose laid flat on a plane, a pose moved along its own z axis."""

from __future__ import annotations

import numpy as np


def _interp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Pose between a and b (4, 4): position linear, rotation along the geodesic."""
    out = np.eye(4)
    out[:3, 3] = (1 - s) * a[:3, 3] + s * b[:3, 3]
    rel = a[:3, :3].T @ b[:3, :3]
    angle = np.arccos(np.clip((np.trace(rel) - 1) / 2, -1.0, 1.0))
    if angle < 1e-9:
        out[:3, :3] = a[:3, :3]
        return out
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    norm = np.linalg.norm(axis)
    if norm < 1e-9:  # 180 degrees: any perpendicular axis
        w, v = np.linalg.eigh(rel + rel.T)
        axis = v[:, np.argmax(w)]
    else:
        axis = axis / norm
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    th = s * angle
    out[:3, :3] = a[:3, :3] @ (np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k)
    return out


def _onto_plane(pose: np.ndarray, plane_pose: np.ndarray) -> np.ndarray:
    """`pose` (4, 4) laid flat on the plane through `plane_pose` (its z axis the normal): the
    position projected onto the plane, z along the normal, the heading kept in the plane."""
    n, o = plane_pose[:3, 2], plane_pose[:3, 3]
    out = np.eye(4)
    x = pose[:3, 0] - (pose[:3, 0] @ n) * n
    x /= np.linalg.norm(x)
    out[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    out[:3, 3] = pose[:3, 3] - ((pose[:3, 3] - o) @ n) * n
    return out


def _offset(pose: np.ndarray, along_z: float) -> np.ndarray:
    out = pose.copy()
    out[:3, 3] = pose[:3, 3] + along_z * pose[:3, 2]
    return out
