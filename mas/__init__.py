"""MAS: the robot's daemon (perception, terrain model, drivers, local safety)."""
