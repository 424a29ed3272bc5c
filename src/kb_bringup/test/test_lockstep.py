"""The lock-step protocol with a real node process: a period whose input was lost is asked for
again on /kb/resend, a request is answered with the same bytes, and copies are dropped
(kb_common.lockstep). The test process stands in for the rest of the loop."""
from __future__ import annotations

import threading
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped
from std_msgs.msg import Header

from node_procs import wait_for
from kb_common import msgs
from kb_common.lockstep import CONTROL_QOS, RESEND_S, resend_request
from kb_common.qos import LOOP_QOS
from kb_common.stamps import set_stamp, to_ns
from kb_common.topics import DIAGNOSTICS, EE_POSE, EE_TWIST, RESEND, TISSUE_POSE

pytestmark = pytest.mark.process


@pytest.fixture
def loop_stand_in(ros_env):
    """A node of the test process, spun in a thread: it records /kb/resend and the tissue pose."""
    rclpy.init()
    node = rclpy.create_node("loop_stand_in")
    seen = {"requests": [], "poses": [], "status": {}}
    node.create_subscription(Header, RESEND, lambda m: seen["requests"].append((m.frame_id.split()[0],
                                                                                to_ns(m.stamp))), CONTROL_QOS)
    node.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: seen["status"].update(
        {s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), 10)
    node.create_subscription(PoseStamped, TISSUE_POSE, seen["poses"].append, LOOP_QOS, raw=True)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node, seen
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    thread.join(5)


def test_a_lost_input_is_asked_for_again_and_a_request_is_answered_with_the_same_bytes(procs, loop_stand_in):
    node, seen = loop_stand_in
    tissue = procs.node("ros2run", "kb_tissue_sim", "tissue_sim")
    pose = node.create_publisher(PoseStamped, EE_POSE, LOOP_QOS)
    twist = node.create_publisher(TwistStamped, EE_TWIST, LOOP_QOS)
    wait_for(lambda: pose.get_subscription_count() and twist.get_subscription_count() or tissue.poll() is not None,
             60.0, "tissue_sim to subscribe")
    assert tissue.poll() is None, tissue.communicate()[1]

    # period 0's pose arrives, its twist is "lost": tissue_sim asks for period 0 again
    pose.publish(msgs.pose(0, "world", (0.4, 0.0, 0.15)))
    wait_for(lambda: ("tissue_sim", 0) in seen["requests"], 30.0, "a re-send request for period 0")
    assert seen["poses"] == []

    # the twist comes (as a re-send would bring it), then the pose again: one period, computed once
    twist.publish(msgs.twist(0, "world", (0.0, 0.0, 0.0)))
    pose.publish(msgs.pose(0, "world", (0.4, 0.0, 0.15)))
    wait_for(lambda: len(seen["poses"]) == 1, 30.0, "tissue_sim's period 0")

    # someone downstream lost it: a request for period 0 gets the same bytes again
    request = node.create_publisher(Header, RESEND, CONTROL_QOS)
    wait_for(lambda: request.get_subscription_count() > 0, 30.0, "tissue_sim to take requests")
    request.publish(resend_request("a_node_downstream", 0))
    wait_for(lambda: len(seen["poses"]) == 2, 30.0, "period 0 published again")
    assert seen["poses"][0] == seen["poses"][1]
    assert tissue.poll() is None

    # a request without the run's token is dropped and counted; a flood re-sends once per RESEND_S
    forged = Header(frame_id="a_node_downstream")
    set_stamp(forged.stamp, 0)
    request.publish(forged)

    def status(key):
        return int(seen["status"].get("tissue_sim", {}).get(key, 0))
    wait_for(lambda: status("forged re-send requests") == 1, 30.0, "the forged request counted")
    t0, flood = time.monotonic(), 100
    for _ in range(flood):  # CONTROL_QOS keeps 10: some are not delivered, whatever the node does
        request.publish(resend_request("a_node_downstream", 0))
    wait_for(lambda: status("re-send requests held") > 0 and len(seen["poses"]) == 1 + status("periods re-sent"),
             30.0, "tissue_sim's counts of the flood")
    resent_in_flood = status("periods re-sent") - 1
    assert resent_in_flood <= 1 + (time.monotonic() - t0) / RESEND_S  # not one per request
    assert seen["poses"][-1] == seen["poses"][0]
    assert tissue.poll() is None


def test_a_ready_announcement_without_the_runs_token_starts_nothing(ros_env, monkeypatch):
    """The run_id is public (/d2m2_plant/get_parameters): announcing every node ready with it, as
    the plant's ReadyNodes took it, does not count; the token under the run's secret does."""
    from diagnostic_msgs.msg import KeyValue

    from kb_common.lockstep import SECRET_ENV, ReadyNodes, token
    from kb_common.topics import READY
    monkeypatch.setenv(SECRET_ENV, "the run's secret")
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        plant = rclpy.create_node("d2m2_plant", context=context)
        ready = ReadyNodes(plant, "run-1", ["tissue_sim", "force_filter"])
        hostile = rclpy.create_node("hostile", context=context)
        pub = hostile.create_publisher(KeyValue, READY, CONTROL_QOS)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(plant)
        wait_for(lambda: executor.spin_once(timeout_sec=0.05) or pub.get_subscription_count(), 30.0, "matching")
        for name in ("tissue_sim", "force_filter"):
            pub.publish(KeyValue(key=name, value="run-1"))
        wait_for(lambda: executor.spin_once(timeout_sec=0.05) or ready.forged == 2, 30.0, "the forged ones")
        assert ready.missing() == ["force_filter", "tissue_sim"]
        pub.publish(KeyValue(key="tissue_sim", value=token("ready", "tissue_sim", "run-1")))
        wait_for(lambda: executor.spin_once(timeout_sec=0.05) or ready.missing() == ["force_filter"], 30.0,
                 "the genuine one")
    finally:
        rclpy.shutdown(context=context)
