"""Magnetic adhesion of the arrays: the force law and its per-step application.

Each foot's permanent-magnet array pulls on steel with a force that falls with the air gap g.
We use a dipole-like law F(g) = F0 * s / (1 + g / g0)^2 with the holding force at contact
F0 = 1500 N and g0 = 1.46 mm, so F(1 mm) = 0.35 F0 = 525 N per array (untouched mode) and
F(12 mm) = 18 N (released); `s` scales one array (randomisation, a weak-array fault).
models/README.md gives the reasoning. The twin measures g every physics step as the smallest
distance among the array's contacts (only steel geoms collide with arrays, within the 30 mm
detection gap), and sets the array's adhesion actuator to F(g); no contact means no force.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class MagnetLaw:
    """F(g) = scale * holding_force_n / (1 + g / decay_m)^2 for 0 <= g <= reach_m, else 0."""

    holding_force_n: float = 1500.0
    decay_m: float = 0.00146
    reach_m: float = 0.03

    def force(self, gap_m: float, scale: float = 1.0) -> float:
        if not np.isfinite(gap_m) or gap_m > self.reach_m:
            return 0.0
        g = max(gap_m, 0.0)
        return scale * self.holding_force_n / (1.0 + g / self.decay_m) ** 2


class MagnetArrays:
    """Sets both adhesion actuators from the measured gaps; call `update()` before each step.

    The gap comes from each array's `*_array_steel` contact sensor (smallest distance among
    the array's contacts, which exist only with steel within the detection gap); it is the value
    MuJoCo computed in the previous step, a one-step (4 ms) lag.
    """

    def __init__(self, model: mujoco.MjModel, prefix: str, law: MagnetLaw | None = None):
        self.law = law or MagnetLaw()
        self.actuator_ids = [model.actuator(f"{prefix}{f}_magnet").id for f in ("front", "rear")]
        self.sensor_adr = [
            int(model.sensor_adr[model.sensor(f"{prefix}{f}_array_steel").id])
            for f in ("front", "rear")
        ]
        self.scale = [1.0, 1.0]
        self.gap_m = [float("inf"), float("inf")]
        self.force_n = [0.0, 0.0]

    def update(self, data: mujoco.MjData) -> None:
        sd = data.sensordata
        ctrl = data.ctrl
        law = self.law
        f0, g0, reach = law.holding_force_n, law.decay_m, law.reach_m
        for k in (0, 1):
            adr = self.sensor_adr[k]
            if sd[adr] > 0.0:
                g = float(sd[adr + 1])
                self.gap_m[k] = g
                if g <= reach:
                    g = g if g > 0.0 else 0.0
                    f = self.scale[k] * f0 / ((1.0 + g / g0) * (1.0 + g / g0))
                else:
                    f = 0.0
            else:
                self.gap_m[k] = float("inf")
                f = 0.0
            self.force_n[k] = f
            ctrl[self.actuator_ids[k]] = f
