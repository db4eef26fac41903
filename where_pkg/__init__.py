"""where_pkg: fusing the humans detected by a Perception Sensor Network (ROS-free core)."""

__version__ = "0.1.0"
