"""Magnetic adhesion of the arrays: the force law and its per-step application.

Each foot's permanent-magnet array pulls on steel with a force that falls with the air gap g.
We use a dipole-like law F(g) = F0 * s / (1 + g / g0)^2 with the holding force at contact
F0 = 1500 N and g0 = 1.46 mm, so F(1 mm) = 0.35 F0 = 525 N per array (untouched mode) and
F(12 mm) = 18 N (released); `s` scales one array (randomisation, a weak-array fault).
models/README.md gives the reasoning. Each physics step the twin takes g as the nearest distance
among the array's contacts (only steel geoms collide with arrays, within the 30 mm detection gap)
and sets the array's adhesion actuator to F(g); no contact means no force. While an array hovers
(untouched), g is instead the range under its centre (its range sensor), where that agrees with
the nearest steel: with the nearest distance, a hovering foot that tilts by half a degree (its
wheels sit mid-foot) brings one corner nearer, pulls harder the more it tilts, and snaps down.
A touched array keeps the nearest distance: pressed onto the steel, any part in contact pulls
it flat with F0.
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

    Hovering (untouched, `hover[k]`, set by the twin), the gap is the array's air gap at its
    centre: the range under it (the `*_gap` rangefinder, less its 0.5 mm inset) wherever that
    agrees within `agree_m` with the nearest steel the array's `*_array_steel` contact sensor
    finds, and the pull is levelled (`_level`); else, and always when touched or released, that
    nearest distance. Both sensors are the values MuJoCo computed in the previous step (4 ms).

    The levelling wrench is computed on the contacts the coming step will split the pull over
    (kinematics and collision at the current positions, which `mj_step` then recomputes
    identically), not on the previous step's: where a contact set flickers (an array passing
    the edge of a box buried in another, whose side face gives a contact with a horizontal
    normal for a step or two), a wrench one step late pushed the foot 100 N sideways and down,
    the next step pulled it back, and the foot bounced itself off the steel (inspect-i seed 2).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        prefix: str,
        law: MagnetLaw | None = None,
        range_inset_m: float = 0.0005,
        agree_m: float = 0.004,
    ):
        self.model = model
        self.law = law or MagnetLaw()
        self.range_adr = [
            int(model.sensor_adr[model.sensor(f"{prefix}{f}_gap").id]) for f in ("front", "rear")
        ]
        self.range_inset_m = range_inset_m
        self.agree_m = agree_m
        self.actuator_ids = [model.actuator(f"{prefix}{f}_magnet").id for f in ("front", "rear")]
        sensors = [model.sensor(f"{prefix}{f}_array_steel") for f in ("front", "rear")]
        self.sensor_adr = [int(model.sensor_adr[s.id]) for s in sensors]
        self.geom_ids = [model.geom(f"{prefix}{f}_array").id for f in ("front", "rear")]
        self.body_ids = [model.geom_bodyid[g] for g in self.geom_ids]
        self.scale = [1.0, 1.0]
        self.hover = [True, True]  # untouched: the twin sets these from the lift modes
        self.gap_m = [float("inf"), float("inf")]
        self.force_n = [0.0, 0.0]
        self._pull = [0.0, 0.0]  # the pull each array's level() applies this step
        self._data = None  # the MjData whose arrays `_views` holds
        self._data_views: tuple = ()

    def update(self, data: mujoco.MjData) -> None:
        """The whole law for the coming step, standing alone (`Twin.step` splits it around
        `mj_step1`, which computes the coming step's contacts anyway)."""
        if self.set_pull(data):
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_collision(self.model, data)
        self.level(data)

    def _views(self, data: mujoco.MjData) -> tuple:
        """The arrays of `data` this law reads and writes every step, looked up once per data
        (an MjData's buffers never move; making a view costs more than the step's arithmetic)."""
        if data is not self._data:
            self._data = data
            self._data_views = (
                data.sensordata,
                data.ctrl,
                [data.xfrc_applied[b] for b in self.body_ids],
                [data.xipos[b] for b in self.body_ids],
                [data.xmat[b] for b in self.body_ids],
            )
        return self._data_views

    def set_pull(self, data: mujoco.MjData) -> bool:
        """The actuators' pull from the sensors of the step before; True if a hovering array
        is to be levelled (`level`, on the coming step's contacts)."""
        sd, ctrl = self._views(data)[:2]
        law = self.law
        f0, g0, reach = law.holding_force_n, law.decay_m, law.reach_m
        level = [0.0, 0.0]  # hovering over steel: the pull to level (`_level`)
        for k in (0, 1):
            adr = self.sensor_adr[k]
            centred = False  # hovering over steel: the pull is levelled (`_level`)
            if sd[adr] > 0.0:
                g = float(sd[adr + 1])
                r = float(sd[self.range_adr[k]])
                if self.hover[k] and r >= 0.0 and abs(r - self.range_inset_m - g) <= self.agree_m:
                    g = r - self.range_inset_m
                    centred = True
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
            level[k] = f if centred else 0.0
        self._pull = level
        return level[0] > 0.0 or level[1] > 0.0

    def level(self, data: mujoco.MjData) -> None:
        """The levelling wrenches (`_level`) on the contacts in `data` now."""
        xfrc = self._views(data)[2]
        pull = self._pull
        if pull[0] <= 0.0 and pull[1] <= 0.0:  # nothing to level: no wrench on either array
            xfrc[0].fill(0.0)
            xfrc[1].fill(0.0)
            return
        n = data.ncon
        geoms = data.contact.geom[:n].tolist() if n else []
        for k in (0, 1):
            self._level(data, k, pull[k], geoms)

    def _level(self, data: mujoco.MjData, k: int, f: float, geoms: list | None = None) -> None:
        """Make the actuator's pull act as the array's: `f` along its normal, no moment.

        MuJoCo splits an adhesion actuator's force equally over the body's contacts, along each
        contact's normal. Where two steel boxes overlap (a bar junction) those contacts crowd to
        one side: the split puts 10-20 N m on a hovering foot, which no magnet array does.
        While an array hovers over steel, an external wrench on it cancels the difference
        between that split and a pull `f` straight along its normal through its centre
        (f = 0: nothing is applied). `geoms`: the contacts' geom pairs, if already listed.
        """
        _, _, xfrcs, xiposes, xmats = self._views(data)
        xfrc = xfrcs[k]
        xfrc.fill(0.0)
        if f <= 0.0 or data.ncon == 0:
            return
        if geoms is None:
            geoms = data.contact.geom[: data.ncon].tolist()
        gid = self.geom_ids[k]
        # A handful of contacts: plain floats beat numpy's per-call cost (this runs every step).
        idx = [i for i, (g1, g2) in enumerate(geoms) if g1 == gid or g2 == gid]
        if not idx:
            return
        con = data.contact
        s = f / len(idx)
        cx, cy, cz = xiposes[k].tolist()
        fx = fy = fz = mx = my = mz = 0.0  # the split's force and moment about the centre
        rows = zip(idx, con.frame[idx, :3].tolist(), con.pos[idx].tolist(), strict=True)
        for i, (nx, ny, nz), (qx, qy, qz) in rows:
            if geoms[i][0] == gid:  # the normal points from geom 1 to geom 2: towards the steel
                px, py, pz = nx * s, ny * s, nz * s
            else:
                px, py, pz = -nx * s, -ny * s, -nz * s
            ax, ay, az = qx - cx, qy - cy, qz - cz
            fx += px
            fy += py
            fz += pz
            mx += ay * pz - az * py
            my += az * px - ax * pz
            mz += ax * py - ay * px
        rot = xmats[k]  # the array's normal is its body's z axis, pointing away
        xfrc[0] = f * -rot[2] - fx
        xfrc[1] = f * -rot[5] - fy
        xfrc[2] = f * -rot[8] - fz
        xfrc[3] = -mx
        xfrc[4] = -my
        xfrc[5] = -mz
