"""A hostile participant on the lock-step protocol's topics, run as its own process by test_security.py:

    python hostile_protocol.py

Once kb_run's recorder is in the graph (kb_run refuses to start the loop beside an endpoint of a
suite topic) it reads the run's run_id from the plant's parameters (a public value) and announces
every node ready on /kb/ready with it, ten times a second, until the loop starts (the first /clock). For each period of /clock it then asks for that period again on
/kb/resend three times, in each node's name, and tells the plant on /kb/recorded that the
recorder is 10 s ahead. Prints how many messages it sent at exit.
"""
import time

import rclpy
from diagnostic_msgs.msg import KeyValue
from rcl_interfaces.srv import GetParameters
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from kb_common import lean
from kb_common.lockstep import CONTROL_QOS
from kb_common.qos import LOOP_QOS
from kb_common.stamps import NS, set_stamp, to_ns
from kb_common.topics import CLOCK, CONTROL_PUBLISHERS, READY, RECORDED, RESEND

NODES = ("tissue_sim", "force_filter", "force_reference", "adaptive_force_controller", "kb_recorder")


def run_id(node) -> str:
    client = node.create_client(GetParameters, "/d2m2_plant/get_parameters")
    client.wait_for_service()
    future = client.call_async(GetParameters.Request(names=["run_id"]))
    rclpy.spin_until_future_complete(node, future)
    return future.result().values[0].string_value


def main():
    rclpy.init()
    node = rclpy.create_node("hostile")
    while "kb_recorder" not in node.get_node_names():
        time.sleep(0.05)
    rid = run_id(node)
    ready, resend, recorded = (node.create_publisher(t, topic, CONTROL_QOS)
                               for t, topic in ((KeyValue, READY), (Header, RESEND), (Header, RECORDED)))
    sent = {"ready": 0, "resend": 0, "recorded": 0}
    started = []

    def announce():
        if not started:
            for name in NODES:
                ready.publish(KeyValue(key=name, value=rid))
                sent["ready"] += 1

    def on_clock(msg):
        started.append(True)
        ns = to_ns(msg.clock)
        for name in CONTROL_PUBLISHERS[RESEND] * 3:
            request = Header(frame_id=name)
            set_stamp(request.stamp, ns)
            resend.publish(request)
            sent["resend"] += 1
        ahead = Header(frame_id=rid)
        set_stamp(ahead.stamp, ns + 10 * NS)
        recorded.publish(ahead)
        sent["recorded"] += 1

    node.create_timer(0.1, announce)
    node.create_subscription(Clock, CLOCK, on_clock, LOOP_QOS)
    try:
        lean.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        print(" ".join(f"{k} {n}" for k, n in sent.items()), flush=True)
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
