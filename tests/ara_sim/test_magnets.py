"""The levelling wrench of a hovering array against a numpy computation of the same law."""

import mujoco
import numpy as np

from ara_sim.twin import Twin
from scenes.catalog import build_scene


def _expected_wrench(m, d, geom: int, body: int, f: float) -> np.ndarray:
    """`f` along the array's normal through its centre, less MuJoCo's equal split of `f` over
    the array's contacts (along each contact's normal, towards the steel)."""
    n = d.ncon
    geoms = d.contact.geom[:n]
    mine = np.flatnonzero((geoms[:, 0] == geom) | (geoms[:, 1] == geom))
    if f <= 0.0 or mine.size == 0:
        return np.zeros(6)
    sign = np.where(geoms[mine, 0] == geom, 1.0, -1.0)[:, None]
    push = sign * d.contact.frame[mine, :3] * (f / mine.size)
    arm = d.contact.pos[mine] - d.xipos[body]
    normal = -d.xmat[body].reshape(3, 3)[:, 2]
    return np.concatenate([f * normal - push.sum(0), -np.cross(arm, push).sum(0)])


def test_hovering_arrays_are_levelled_as_the_law_says():
    levelled = 0
    for seed in (0, 1, 2, 3):
        twin = Twin(build_scene("random-jump", seed))
        m, d, arrays = twin.model, twin.data, twin.magnets
        for _ in range(10):
            twin.step(5)
            if arrays.set_pull(d):
                mujoco.mj_step1(m, d)
                arrays.level(d)
                for k in (0, 1):
                    body = arrays.body_ids[k]
                    expected = _expected_wrench(m, d, arrays.geom_ids[k], body, arrays._pull[k])
                    assert np.allclose(d.xfrc_applied[body], expected, rtol=1e-9, atol=1e-9)
                    levelled += bool(np.any(expected))
                mujoco.mj_step2(m, d)
    assert levelled > 0


def test_no_pull_leaves_no_wrench():
    twin = Twin(build_scene("random-jump", 0))
    m, d, arrays = twin.model, twin.data, twin.magnets
    d.xfrc_applied[arrays.body_ids] = 5.0  # whatever was there
    arrays.hover = [False, False]  # touched or released: no levelling
    arrays.set_pull(d)
    mujoco.mj_step1(m, d)
    arrays.level(d)
    assert not np.any(d.xfrc_applied[arrays.body_ids])
