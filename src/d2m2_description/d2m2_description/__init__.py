"""URDF of a documented 5-DOF direct-drive stand-in for the D2M2 robot, and Pinocchio model helpers."""
