"""Robot software: structure graph (Alg. 4), route (Alg. 5), free space (Alg. 6), RRT."""
