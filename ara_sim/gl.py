"""Pick MuJoCo's headless OpenGL backend before MuJoCo is imported: EGL, else OSMesa.

MuJoCo reads `MUJOCO_GL` once, when `mujoco` is first imported, so `ara_sim/__init__` calls
`select_backend()` first thing. A value the user set is kept.
"""

from __future__ import annotations

import ctypes.util
import os


def select_backend() -> str | None:
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
    return None
