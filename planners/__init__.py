"""Robot software: structure graph (Algorithm 4), route (Algorithm 5), free space (Algorithm 6), RRT."""
