"""Shared ROS plumbing of the suite: QoS, parameter declaration and validation, message conversions, node entry points."""
