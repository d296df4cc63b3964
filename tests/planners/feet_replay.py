"""Replaying a planned route's actions on the feet's ground positions, for tests."""

from __future__ import annotations

import math

import numpy as np


def pivot_feet(feet: dict[str, np.ndarray], pivot) -> None:
    """Turn the foot that is not `pivot.base` about the base foot by `pivot.angle_rad`
    (counter-clockwise seen from above), in `feet` ({"front": xy, "rear": xy})."""
    other = "rear" if pivot.base == "front" else "front"
    rel = feet[other] - feet[pivot.base]
    c, s = math.cos(pivot.angle_rad), math.sin(pivot.angle_rad)
    feet[other] = feet[pivot.base] + np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
