"""Robot software: Backend protocol, switching, wheels, inch-worm IK, serial backends."""
