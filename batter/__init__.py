"""Robot Batter runtime: the Event C game world and the robot that plays it."""

__version__ = "0.1.0"
