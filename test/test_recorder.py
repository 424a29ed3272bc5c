"""The recorder's bag round trip: what is published is what rosbags reads back, stamps as log times."""
import threading

import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64MultiArray

from bag_io import custom_data, read_topics, stamp_ns
from conftest import wait_for
from kb_common import lean, msgs
from kb_common.qos import LOOP_QOS
from kb_bringup.recorder import Recorder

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
    wait_for(lambda: recorder.counts["/test/wrench"] == 50 and recorder.counts["/test/theta"] == 50, 20.0,
             "50 messages per topic")
    stop.set()
    spinner.join(10)
    recorder.close()
    talker.destroy_node()
    recorder.destroy_node()

    topics = read_topics(bag)
    wrenches = topics["/test/wrench"]
    assert len(wrenches) == 50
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
