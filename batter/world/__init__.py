"""The game world: MJCF, contacts, levels, goalies, sensors, referee and the game loop."""
