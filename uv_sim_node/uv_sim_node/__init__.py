"""Underwater vehicle simulator: pure cores in ``core``, ROS 2 nodes in ``nodes``."""
