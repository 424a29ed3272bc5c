"""The suite as data and its in-process loop: the nodes and what they publish, the scenario checked against every node's parameters, the in-process engine (no rclpy)."""
