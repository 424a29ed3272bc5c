"""The recorder's bag round trip: what is published is what rosbags reads back, stamps as log times."""
import threading

import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64MultiArray

from rosbags.typesys import Stores, get_typestore

from bag_io import custom_data, read_raw, read_topics, stamp_ns
from node_procs import wait_for
from kb_common import lean, msgs
from kb_common.qos import LOOP_QOS
from kb_bringup.recorder import Recorder

pytestmark = pytest.mark.process

TOPICS = (("/test/wrench", "geometry_msgs/msg/WrenchStamped"), ("/test/theta", "std_msgs/msg/Float64MultiArray"))


@pytest.fixture
def ros(ros_env):
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_round_trip_through_rosbags(ros, tmp_path):
    bag = tmp_path / "bag"
    recorder = Recorder(str(bag), TOPICS, {"kb.run": "controller: adaptive\n"})
    stop = threading.Event()
    spinner = threading.Thread(target=lean.spin, args=(recorder, stop.is_set))
    spinner.start()
    talker = rclpy.create_node("talker")
    pub_w = talker.create_publisher(WrenchStamped, "/test/wrench", LOOP_QOS)
    pub_t = talker.create_publisher(Float64MultiArray, "/test/theta", LOOP_QOS)
    wait_for(lambda: pub_w.get_subscription_count() and pub_t.get_subscription_count(), 20.0, "the recorder")
    for i in range(50):
        pub_w.publish(msgs.wrench(i * 1_000_000 + 7, "world", (0.1 * i, -2.0, 3.5 + i), (0.0, 1e-3, 0.0)))
        pub_t.publish(Float64MultiArray(data=[0.04, 0.5, 50.0 + i]))
    pub_w.publish(b"\x00\x01\x00\x00ab")  # too short for a stamp: recorded all the same, the recorder goes on
    pub_w.publish(msgs.wrench(50 * 1_000_000 + 7, "world", (5.0, -2.0, 53.5), (0.0, 1e-3, 0.0)))
    wait_for(lambda: recorder.counts["/test/wrench"] == 52 and recorder.counts["/test/theta"] == 50, 20.0,
             "52 and 50 messages")
    stop.set()
    spinner.join(10)
    recorder.close()
    talker.destroy_node()
    recorder.destroy_node()

    raw = read_raw(bag, "/test/wrench")
    assert len(raw) == 52 and raw[50] == (49 * 1_000_000 + 7, b"\x00\x01\x00\x00ab")  # at the latest stamp
    typestore = get_typestore(Stores.ROS2_JAZZY)
    wrenches = [(log_ns, typestore.deserialize_cdr(data, "geometry_msgs/msg/WrenchStamped"))
                for log_ns, data in raw[:50] + raw[51:]]
    topics = read_topics(bag, {"/test/theta"})
    for i, (log_ns, m) in enumerate(wrenches):
        assert log_ns == stamp_ns(m) == i * 1_000_000 + 7
        assert (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z) == (0.1 * i, -2.0, 3.5 + i)
        assert m.wrench.torque.y == 1e-3 and m.header.frame_id == "world"
    assert [list(m.data) for _, m in topics["/test/theta"]] == [[0.04, 0.5, 50.0 + i] for i in range(50)]
    assert custom_data(bag)["kb.run"] == {"controller": "adaptive"}


def test_close_twice_is_harmless(ros, tmp_path):
    recorder = Recorder(str(tmp_path / "bag"), TOPICS, {})
    recorder.close()
    recorder.close()
    assert read_topics(tmp_path / "bag") == {}
    recorder.destroy_node()


def test_messages_the_recorder_lost_are_named_not_blamed_on_a_node(ros, ros_env, tmp_path):
    from kb_bringup import run_watch
    from kb_suite.suite import recorded_topics
    recorder = Recorder(str(tmp_path / "bag"), recorded_topics(), {}, 10, 1_000_000)
    stop = threading.Event()
    spinner = threading.Thread(target=lean.spin, args=(recorder, stop.is_set))
    spinner.start()
    talker = rclpy.create_node("talker")
    pub_c = talker.create_publisher(WrenchStamped, "/d2m2/wrench_command", LOOP_QOS)
    pub_t = talker.create_publisher(Float64MultiArray, "/adaptive_force_controller/parameter_estimates", LOOP_QOS)
    try:
        wait_for(lambda: pub_c.get_subscription_count() and pub_t.get_subscription_count(), 20.0, "the recorder")
        for i in (0, 1, 2, 3, 5, 6, 7, 8, 9):  # period 4 lost
            pub_c.publish(msgs.wrench(i * 1_000_000, "world", (0.0, 0.0, 1.0)))
        for _ in range(7):
            pub_t.publish(msgs.float64_array((0.04, 0.5, 50.0)))
        counts = recorder.counts
        wait_for(lambda: counts["/d2m2/wrench_command"] == 9 and counts["/adaptive_force_controller/parameter_estimates"] == 7,
                 20.0, "9 commands and 7 estimates")
        message = run_watch.stall_message(recorder, 1_000_000)
    finally:
        stop.set()
        spinner.join(10)
        recorder.close()
        talker.destroy_node()
        recorder.destroy_node()
    assert run_watch.lost(recorder, 1_000_000) == {"/d2m2/wrench_command": 1, "/adaptive_force_controller/parameter_estimates": 2}
    assert message.startswith("the recorder lost 1 message(s) of /d2m2/wrench_command, 2 message(s) of "
                              "/adaptive_force_controller/parameter_estimates")
    assert "bag is incomplete" in message
