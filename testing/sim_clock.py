"""A /clock of the test's own for nodes run with sim time: the fixture `clock` (import it into a test module)."""
import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock

from kb_common.qos import LOOP_QOS


@pytest.fixture
def clock(ros_env):
    """Publish /clock from this test at ~100 Hz wall time, 1 ms of sim time per tick (LOOP_QOS)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("test_clock", context=context)
    pub = node.create_publisher(Clock, "/clock", LOOP_QOS)
    ticks = [0]

    def tick():
        msg = Clock()
        msg.clock.sec, ms = divmod(ticks[0], 1000)
        msg.clock.nanosec = ms * 1_000_000
        pub.publish(msg)
        ticks[0] += 1

    node.create_timer(0.01, tick)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    yield ticks
    stop.set()
    thread.join(5)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
