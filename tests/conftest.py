"""Test session set-up: pick the headless GL backend before any test module imports MuJoCo."""

import ara_sim  # noqa: F401  (ara_sim.gl.select_backend runs on import)
