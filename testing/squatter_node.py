"""A node that takes a suite node's name, run as its own process by test_security.py:

    python squatter_node.py NAME [AFTER [DELAY_S]]

An idle rclpy node named NAME whose parameter services answer (it accepts any parameter). With
AFTER, it is created only once a node named AFTER is in the graph (and DELAY_S s of wall time
later): a squatter that comes during a run. Prints "up" once its node exists.
"""
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException


def main():
    name, after = sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None
    delay = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
    rclpy.init()
    if after is not None:
        probe = rclpy.create_node("squatter_probe")
        while after not in probe.get_node_names():
            time.sleep(0.05)
        probe.destroy_node()
        time.sleep(delay)
    node = rclpy.create_node(name, allow_undeclared_parameters=True)
    print("up", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
