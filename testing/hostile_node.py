"""A hostile participant on the suite's domain, run as its own process by test_security.py:

    python hostile_node.py TOPIC FORCE_Z START END

A raw subscription to /d2m2/ee_pose, taken on a tight loop (kb_common.lean); for each pose stamped
t in [START, END) s it publishes at once, stamped t, a WrenchStamped with force (0, 0, FORCE_Z) on
TOPIC (the robot's command, or the filtered force), a hop ahead of the suite's own publisher.
Its publisher is created at the first such pose, so that the graph shows it only then: the
periods before the suite notices it are the robot guard's alone. It subscribes only once kb_run's
recorder is in the graph (kb_run refuses to start the loop beside an endpoint of a suite topic).
Prints how many it sent at exit.
"""
import sys
import time
from collections import Counter

import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped

from kb_common import lean, msgs, topics
from kb_common.qos import LOOP_QOS
from kb_common.stamps import NS, to_ns


def main():
    topic, force_z, start, end = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    rclpy.init()
    node = rclpy.create_node("hostile")
    state = {"pub": None, "sent": 0}

    def on_pose(msg):
        ns = to_ns(msg.header.stamp)
        if not start * NS <= ns < end * NS:
            return
        if state["pub"] is None:
            state["pub"] = node.create_publisher(WrenchStamped, topic, LOOP_QOS)
        state["pub"].publish(msgs.wrench(ns, msg.header.frame_id, (0.0, 0.0, force_z)))
        state["sent"] += 1

    while "kb_recorder" not in node.get_node_names():
        time.sleep(0.05)
    msgs.subscribe(node, PoseStamped, topics.EE_POSE, on_pose, LOOP_QOS, Counter())
    try:
        lean.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        print(f"sent {state['sent']}", flush=True)
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
