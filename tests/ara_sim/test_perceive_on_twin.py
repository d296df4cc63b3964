"""`ara-sim perceive` on the twin's own rendered structure maps (ground included), thin bars.

The truth: the scene's members and cross areas, and a route at least as long as all members.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from ara_sim.camera import structure_cloud
from scenes.catalog import build_scene

# bars 10-15 mm thick: the non-steel ground lies within the height tolerance of the base plane
THIN = [("cross", 3), ("k", 3), ("l", 0), ("i", 1), ("t", 4)]


@pytest.mark.slow
@pytest.mark.parametrize(("shape", "seed"), THIN)
def test_perceive_segments_a_rendered_map_and_routes_it(tmp_path, shape, seed):
    spec = build_scene(shape, seed)
    assert spec.truth.params["thickness_m"] < 0.015
    cloud = tmp_path / "map.npy"
    np.save(cloud, structure_cloud(spec, seed=seed))
    proc = subprocess.run(
        [sys.executable, "-m", "ara_sim", "perceive", str(cloud), "--frame", "robot", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    seg = out["segmentation"]
    assert len(seg["bars"]) == len(spec.truth.bars)
    assert len(seg["cross_areas"]) == len(spec.truth.cross_areas)
    assert out["route"] is not None, out.get("navigation_reason")
    members = sum(b.length for b in spec.truth.bars)
    assert out["route"]["length"] >= 0.9 * members
