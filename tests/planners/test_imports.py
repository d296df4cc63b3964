"""The planners are robot software: they must not pull in the twin or its libraries."""

from __future__ import annotations

import subprocess
import sys

MODULES = (
    "errors",
    "edge_list",
    "tjoin",
    "euler",
    "route",
    "footprint",
    "free_space",
    "graph",
    "rrt",
)
FORBIDDEN = ("ara_sim", "scenes", "dm_control", "rerun", "trimesh", "mujoco")


def test_planners_import_no_twin_modules():
    code = (
        "import sys\n"
        + "".join(f"import planners.{m}\n" for m in MODULES)
        + f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        + "print(','.join(sorted(bad)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
