"""Robot software: point clouds, planes, boundary (Algorithm 1), area (Algorithm 2), switching,
segmentation (Algorithm 3)."""
