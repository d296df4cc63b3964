"""The controllers' own kinematic copy of the arm, built from `models/ara.xml`.

MuJoCo is used here only as a kinematics library (DESIGN.md): the model is compiled from the
robot's MJCF with the free joint, wheels and lifts removed, so its six degrees of freedom are the
arm joints and the front foot is fixed at the origin. Foot frames are the feet's body frames (x
forward, z out of the sole, origin on the contact plane under the foot's centre).
"""

from __future__ import annotations

import copy
import enum
from pathlib import Path

import mujoco
import numpy as np

MODEL_PATH = Path(__file__).resolve().parents[1] / "models" / "ara.xml"
JOINTS = tuple(f"joint{i}" for i in range(1, 7))
_RIGID = (
    "front_left_wheel",
    "front_right_wheel",
    "rear_left_wheel",
    "rear_right_wheel",
    "front_lift",
    "rear_lift",
)


class Foot(enum.IntEnum):
    FRONT = 0
    REAR = 1

    @property
    def body(self) -> str:
        return "front_foot" if self is Foot.FRONT else "rear_foot"

    @property
    def other(self) -> Foot:
        return Foot.REAR if self is Foot.FRONT else Foot.FRONT


_COMPILED: dict[str, mujoco.MjModel] = {}  # kinematic models by MJCF path, compiled once
_HOME: dict[str, np.ndarray] = {}  # the home keyframe's arm joints by MJCF path


def _compile_kinematic(path: Path) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(path))
    spec.delete(spec.joint("root"))
    for group in (spec.equalities, spec.actuators, spec.sensors, spec.keys):
        for element in list(group):
            spec.delete(element)
    for name in _RIGID:
        spec.delete(spec.joint(name))
    return spec.compile()


def kinematic_model(path: Path = MODEL_PATH) -> mujoco.MjModel:
    """The arm alone: six hinge joints, front foot welded to the world.

    Each call returns a model of its own (a copy of the one compiled at the first call for
    `path`): a controller may change its copy. The MJCF is read once per process (a batch's
    fork server reads it before forking its trials, `ara_sim.fork_warmup`)."""
    key = str(Path(path).resolve())
    if key not in _COMPILED:
        _COMPILED[key] = _compile_kinematic(Path(path))
    return copy.copy(_COMPILED[key])


def home_arm(path: Path = MODEL_PATH) -> np.ndarray:
    """The arm joints of the model's `home` keyframe (the mobile pose); a new array each call."""
    key = str(Path(path).resolve())
    if key not in _HOME:
        model = mujoco.MjModel.from_xml_path(str(path))
        home = model.key("home")
        _HOME[key] = np.array([home.qpos[model.jnt_qposadr[model.joint(j).id]] for j in JOINTS])
    return _HOME[key].copy()


def homogeneous(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


def invert(t: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


class ArmKinematics:
    """Forward kinematics between the feet."""

    def __init__(self, model: mujoco.MjModel | None = None):
        self.model = model or kinematic_model()
        self.data = mujoco.MjData(self.model)
        self.range = np.array([self.model.joint(j).range for j in JOINTS])
        self._bodies = [self.model.body(f.body).id for f in Foot]

    def front_to_rear(self, q: np.ndarray) -> np.ndarray:
        """T_front,rear: the rear foot frame in the front foot frame, (4, 4)."""
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        b = self._bodies[Foot.REAR]
        return homogeneous(self.data.xmat[b].reshape(3, 3), self.data.xpos[b])

    def swing_in_base(self, q: np.ndarray, base: Foot) -> np.ndarray:
        """The swinging foot's frame in the base foot's frame."""
        t = self.front_to_rear(q)
        return t if base is Foot.FRONT else invert(t)

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> bool:
        return bool(
            np.all(q >= self.range[:, 0] + margin) and np.all(q <= self.range[:, 1] - margin)
        )
