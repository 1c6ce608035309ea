"""TABLIS Teleop: whole-body humanoid teleoperation on ROS 2 Jazzy (simulation)."""

__version__ = "0.1.0"
