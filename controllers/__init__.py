"""Robot software: the Backend protocol, switching state machine, wheels, inch-worm IK, serial backends."""
