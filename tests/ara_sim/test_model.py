"""Menagerie-style checks of models/ara.xml and of every scene it is composed into."""

import mujoco
import numpy as np
import pytest

from ara_sim.twin import Twin
from controllers.robot import RobotGeometry
from scenes.catalog import SCENES, build_scene
from scenes.world import MODEL_PATH


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


def test_every_element_is_named(model):
    for kind, count in (
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor),
        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
    ):
        start = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0  # the world body
        for i in range(start, count):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind.name} {i}"


def test_visual_and_collision_geoms_are_apart(model):
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.endswith("_visual"):
            assert (
                model.geom_group[g] == 2
                and model.geom_contype[g] == 0
                and model.geom_conaffinity[g] == 0
            )
        else:
            assert model.geom_group[g] == 3, name
            assert model.geom_contype[g] != 0, name


def test_mass_keyframe_and_design_values(model):
    total = model.body_subtreemass[model.body("front_foot").id]
    assert 8.0 <= total <= 12.0
    assert model.key("home").qpos.shape == (model.nq,)
    geo = RobotGeometry()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    assert model.geom("front_left_wheel").size[0] == pytest.approx(geo.wheel_radius_m)
    housing = model.geom("front_housing").size
    assert sorted(2 * housing) == pytest.approx(
        sorted([geo.foot_length_m, geo.foot_width_m, geo.foot_height_m])
    )
    left = data.xpos[model.body("front_left_wheel").id]
    right = data.xpos[model.body("front_right_wheel").id]
    assert np.linalg.norm(left - right) == pytest.approx(geo.track_m)
    front = data.xpos[model.body("front_foot").id]
    rear = data.xpos[model.body("rear_foot").id]
    assert np.linalg.norm(front - rear) == pytest.approx(geo.foot_spacing_m)
    # joint offsets along the straight arm (thesis section 3.2): link origins spaced as published
    origins = [data.xpos[model.body(f"link{i}").id] for i in range(1, 7)]
    spacing = [np.linalg.norm(b - a) for a, b in zip(origins[:-1], origins[1:], strict=True)]
    assert spacing == pytest.approx(list(geo.arm_offsets_m[1:-1]), abs=1e-9)
    for j in range(1, 7):
        lo, hi = model.joint(f"joint{j}").range
        assert lo < 0 < hi


def test_camera_is_an_xtion(model):
    cam = model.camera("xtion").id
    assert tuple(model.cam_resolution[cam]) == (640, 480)
    fovy = float(model.cam_fovy[cam])
    fovx = 2 * np.degrees(np.arctan(np.tan(np.radians(fovy) / 2) * 640 / 480))
    assert fovy == pytest.approx(45.0) and fovx == pytest.approx(58.0, abs=0.5)


@pytest.mark.parametrize("name", SCENES)
def test_scene_steps_under_random_controls_without_warnings(name):
    twin = Twin(build_scene(name, 1))
    m, d = twin.model, twin.data
    rng = np.random.default_rng(7)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(50):  # 1 s in 20 ms blocks
        ctrl = lo + (hi - lo) * rng.random(m.nu)
        for _ in range(5):
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning), [
        mujoco.mjtWarning(i).name for i, w in enumerate(d.warning) if w.number
    ]
    assert np.all(np.isfinite(d.qpos))
