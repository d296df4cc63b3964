"""Compose a scene's static geometry and the ARA robot into one MJCF world (dm_control.mjcf).

A scene builder returns a `SceneSpec`: static pieces (boxes or trimesh meshes), each marked steel
or not, plus its `SceneTruth`. `compose()` adds the non-steel ground, lights and physics options,
attaches `models/ara.xml` under the namescope `ara/` with a free joint at the spawn pose, and
returns the `mjcf.RootElement`. Only steel geoms carry the collision bit that magnet arrays see
(models/ara.xml: arrays have contype 4; steel has conaffinity 2|4, other geoms 2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

import ara_sim  # noqa: F401  (selects the GL backend before MuJoCo loads)
from scenes.truth import SceneTruth

MODEL_PATH = Path(__file__).resolve().parents[1] / "models" / "ara.xml"
ROBOT_PREFIX = "ara/"

SEAT_DEPTH_M = 0.0003
STEEL_RGBA = (0.42, 0.46, 0.52, 1.0)
GROUND_RGBA = (0.55, 0.5, 0.42, 1.0)


@dataclass(frozen=True)
class StaticPiece:
    """One static geom of a scene: a box (half sizes) or a mesh (vertices, faces)."""

    name: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # w x y z
    size: tuple[float, float, float] | None = None  # box half sizes [m]
    vertices: np.ndarray | None = None  # (V, 3) mesh vertices in the piece frame [m]
    faces: np.ndarray | None = None  # (F, 3) triangle indices
    steel: bool = True


@dataclass(frozen=True)
class SceneSpec:
    """What a scene builder returns: the static pieces and the ground truth."""

    pieces: list[StaticPiece]
    truth: SceneTruth
    ground: bool = True  # a non-steel floor plane at z = 0
    extent_m: float = 8.0  # half size of the floor
    options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PhysicsOptions:
    """Integration settings; see models/README.md for why each value."""

    timestep_s: float = 0.004
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 1.0
    noslip_iterations: int = 2
    iterations: int = 30
    ls_iterations: int = 10


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2)))


def frame_quat(x_axis: np.ndarray, z_axis: np.ndarray) -> tuple[float, float, float, float]:
    """Quaternion (w x y z) of the frame with the given x and z axes (orthonormalised)."""
    z = np.asarray(z_axis, float) / np.linalg.norm(z_axis)
    x = np.asarray(x_axis, float) - z * (z @ x_axis)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    mat = np.column_stack([x, y, z])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.flatten())
    return tuple(float(v) for v in q)


def _parse_robot() -> mjcf.RootElement:
    robot = mjcf.from_path(str(MODEL_PATH))
    robot.find("joint", "root").remove()
    for key in robot.find_all("key"):
        key.remove()
    return robot


_PARSED_AHEAD: list[mjcf.RootElement] = []  # at most one, never attached to anything yet


def load_robot() -> mjcf.RootElement:
    """The robot as an MJCF element tree, ready to attach (free joint and keyframe removed).

    Each call returns a tree of its own (attaching one changes it): the one `parse_robot_ahead`
    made, if it is still there, else a fresh parse of `models/ara.xml`, the same tree.
    """
    if _PARSED_AHEAD:
        return _PARSED_AHEAD.pop()
    return _parse_robot()


def parse_robot_ahead() -> None:
    """Parse the robot now for the next `load_robot()`: a process that forks workers (the
    batch's fork server) does it once, and every worker's first world starts from its own copy
    of that tree instead of parsing the file again (a fifth of a twin's construction)."""
    if not _PARSED_AHEAD:
        _PARSED_AHEAD.append(_parse_robot())


def compose(
    spec: SceneSpec,
    options: PhysicsOptions | None = None,
    with_robot: bool = True,
) -> mjcf.RootElement:
    """Build the world MJCF: ground, steel and other pieces, lights, and the robot at spawn."""
    options = options or PhysicsOptions()
    root = mjcf.RootElement(model=f"ara_{spec.truth.shape}_{spec.truth.seed}")
    root.compiler.angle = "radian"
    opt = root.option
    opt.timestep = options.timestep_s
    opt.integrator = options.integrator
    opt.cone = options.cone
    opt.impratio = options.impratio
    opt.noslip_iterations = options.noslip_iterations
    opt.iterations = options.iterations
    opt.ls_iterations = options.ls_iterations
    root.visual.headlight.ambient = (0.4, 0.4, 0.4)
    root.visual.map.znear = 0.01
    root.visual.map.zfar = 50.0
    getattr(root.visual, "global").offwidth = 640
    getattr(root.visual, "global").offheight = 480

    # steel carries the magnet bit (4) in its conaffinity; everything else only the robot's (2)
    classes = {}
    for name, affinity, rgba in (("steel", 6, STEEL_RGBA), ("nonsteel", 2, GROUND_RGBA)):
        classes[name] = root.default.add("default", dclass=name)
        classes[name].geom.set_attributes(
            contype=1,
            conaffinity=affinity,
            rgba=rgba,
            friction=(0.8, 0.02, 0.001),
            solref=(0.008, 1),
            solimp=(0.99, 0.999, 0.001),
            group=0,
        )
    steel, other = classes["steel"], classes["nonsteel"]
    root.worldbody.add("light", name="sun", pos=(0, 0, 6), dir=(0.2, 0.1, -1), directional=True)
    if spec.ground:
        root.worldbody.add(
            "geom",
            name="ground",
            type="plane",
            dclass=other,
            size=(spec.extent_m, spec.extent_m, 0.1),
        )
    for piece in spec.pieces:
        cls = steel if piece.steel else other
        if piece.size is not None:
            root.worldbody.add(
                "geom",
                name=piece.name,
                type="box",
                dclass=cls,
                size=piece.size,
                pos=piece.pos,
                quat=piece.quat,
            )
        else:
            root.asset.add(
                "mesh",
                name=f"{piece.name}_mesh",
                vertex=np.asarray(piece.vertices, float).flatten(),
                face=np.asarray(piece.faces, int).flatten(),
            )
            root.worldbody.add(
                "geom",
                name=piece.name,
                type="mesh",
                mesh=f"{piece.name}_mesh",
                dclass=cls,
                pos=piece.pos,
                quat=piece.quat,
            )

    if with_robot:
        frame = root.attach(load_robot())
        frame.pos, frame.quat = _spawn_frame(spec)
        frame.add("freejoint", name="root")
    return root


def _spawn_frame(spec: SceneSpec) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Position and quaternion (w x y z) of the robot's attachment frame at the spawn."""
    spawn = spec.truth.spawn
    pos = tuple(float(v) for v in spawn.get("pos", (0.0, 0.0, 0.0)))
    if "quat" in spawn:
        quat = tuple(float(v) for v in spawn["quat"])
    else:
        quat = yaw_quat(float(spawn.get("yaw", 0.0)))
    # seat the wheels 0.3 mm into the steel so their contacts are active from the first
    # step: the magnets' pull then meets the steel at once instead of slamming into it
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, float))
    return tuple(np.asarray(pos) - rot.reshape(3, 3)[:, 2] * SEAT_DEPTH_M), quat


def to_xml(root: mjcf.RootElement) -> tuple[str, dict[str, bytes]]:
    """The world as one XML string plus its assets (meshes are written inline)."""
    return root.to_xml_string(), root.get_assets()


@dataclass(frozen=True)
class _RobotXml:
    """The attached robot's share of a world's XML, as dm_control writes it (`robot_xml`)."""

    compiler: tuple[str, str]  # the world's own compiler line, and the line with the robot's
    defaults: str  # the robot's default classes, last in the world's <default>
    body: str  # the attachment frame's contents: free joint and the robot's bodies
    sections: str  # the sections only the robot has (contact, equality, actuator, sensor)


_ROBOT_XML: list[_RobotXml] = []  # made once per process


def _between(text: str, start: str, end: str) -> tuple[int, int]:
    i = text.index(start)
    return i, text.index(end, i + len(start))


def robot_xml() -> _RobotXml:
    """The robot's share of a world's XML: the difference between a world written with the
    robot and the same world without it, taken once per process (a batch's fork server takes
    it before forking, `ara_sim.fork_warmup`). Writing the robot's 150 elements is most of
    `to_xml` (dm_control formats every number through `np.savetxt`)."""
    if _ROBOT_XML:
        return _ROBOT_XML[0]
    spec = SceneSpec(pieces=[], truth=SceneTruth("robot", 0, {}, []), ground=False)
    full = to_xml(compose(spec))[0]
    bare = to_xml(compose(spec, with_robot=False))[0]
    frame = _frame_line(spec)
    a, b = _between(full, "\n  <compiler", "\n")
    c, d = _between(bare, "\n  <compiler", "\n")
    e, f = _between(full, '\n    <default class="ara/">', "\n  </default>")
    g, h = _between(full, frame, "\n  </worldbody>")
    i, j = _between(full, "\n  </worldbody>", "\n</mujoco>")
    parts = _RobotXml(
        compiler=(bare[c:d], full[a:b]),
        defaults=full[e:f],
        body=full[g + len(frame) : h],
        sections=full[i + len("\n  </worldbody>") : j],
    )
    if _with_robot(bare, spec, parts) != full:  # the split did not capture the difference
        raise RuntimeError("the robot's XML could not be split from a world's")
    _ROBOT_XML.append(parts)
    return parts


def _numbers(values) -> str:
    return " ".join(f"{v:.17g}" for v in values)  # as dm_control writes them (%.17g)


def _frame_line(spec: SceneSpec) -> str:
    pos, quat = _spawn_frame(spec)
    return f'\n    <body pos="{_numbers(pos)}" quat="{_numbers(quat)}" name="{ROBOT_PREFIX}">'


def _with_robot(bare: str, spec: SceneSpec, parts: _RobotXml) -> str:
    """The world `bare` (written without the robot) with the robot's parts put in."""
    own, merged = parts.compiler
    if bare.count(own) != 1 or bare.count("\n  </default>") != 1:
        raise RuntimeError("unexpected world XML: no single compiler line or default section")
    out = bare.replace(own, merged)
    out = out.replace("\n  </default>", parts.defaults + "\n  </default>")
    body = _frame_line(spec) + parts.body
    head, tail = out.split("\n  </worldbody>\n")
    if tail != "</mujoco>\n":
        raise RuntimeError("unexpected world XML: sections after the worldbody")
    return head + body + "\n  </worldbody>" + parts.sections + "\n</mujoco>\n"


def world_xml(spec: SceneSpec, options: PhysicsOptions | None = None) -> tuple[str, dict]:
    """`to_xml(compose(spec, options))`, the same string (tests/scenes/test_world.py), with the
    robot's part written once per process instead of once per world."""
    bare, assets = to_xml(compose(spec, options, with_robot=False))
    return _with_robot(bare, spec, robot_xml()), assets
