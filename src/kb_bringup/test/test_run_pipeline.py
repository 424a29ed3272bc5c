"""The whole node pipeline through kb_run: lock-step, topics, types, frames, stamps, the bag."""
import numpy as np
import pytest

from bag_io import custom_data, read_topics, stamp_ns, topic_types
from kb_suite.suite import NODES, loop_topics

pytestmark = pytest.mark.process

DURATION, RATE = 2.0, 1000.0
N = int(DURATION * RATE)


@pytest.fixture(scope="module")
def adaptive_run(tmp_path_factory):
    from node_procs import Procs, next_domain
    import os
    env = dict(os.environ, ROS_DOMAIN_ID=next_domain(), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    procs = Procs(env)
    bag = tmp_path_factory.mktemp("run") / "adaptive"
    try:
        result = procs.run("kb_run", "--controller", "adaptive", "--duration", DURATION, "--bag", bag, "--seed", 7)
    finally:
        procs.end_all()
    assert result.returncode == 0, result.stderr
    return bag, result, read_topics(bag)


def test_run_reports_success_and_names_every_node(adaptive_run):
    _, result, _ = adaptive_run
    for node in NODES:
        assert f"started {node.name} (pid" in result.stdout
    assert "done in" in result.stdout


def test_one_message_per_period_on_every_loop_topic(adaptive_run):
    _, _, topics = adaptive_run
    period_ns = int(1e9 / RATE)
    for topic, msgtype in loop_topics():
        msgs = topics[topic]
        assert len(msgs) == N, topic
        if msgtype.endswith("Float64MultiArray"):
            continue
        stamps = np.array([stamp_ns(m) if hasattr(m, "header") else m.clock.sec * 10**9 + m.clock.nanosec
                           for _, m in msgs])
        assert np.array_equal(stamps, np.arange(N) * period_ns), f"{topic}: gaps or disorder"


def test_types_and_frames_as_the_interface_says(adaptive_run):
    bag, _, topics = adaptive_run
    types = topic_types(bag)
    for topic, msgtype in loop_topics():
        assert types[topic] == msgtype
    for topic in ("/d2m2/ee_pose", "/tissue/contact_wrench", "/force_sensor/wrench_rate", "/force_reference",
                  "/d2m2/wrench_command", "/adaptive_force_controller/control_input"):
        assert {m.header.frame_id for _, m in topics[topic]} == {"world"}, topic
    joints = topics["/d2m2/joint_states"][0][1]
    assert list(joints.name) == ["j1", "j2", "j3", "j4", "j5"] and len(joints.velocity) == 5


def test_log_time_is_sim_time(adaptive_run):
    _, _, topics = adaptive_run
    for log_ns, msg in topics["/tissue/contact_wrench"]:
        assert log_ns == stamp_ns(msg)


def test_the_force_error_decreases_in_closed_loop(adaptive_run):
    _, _, topics = adaptive_run
    fe = np.array([m.wrench.force.z for _, m in topics["/tissue/contact_wrench"]])
    fd = np.array([m.wrench.force.z for _, m in topics["/force_reference"]])
    err = np.abs(fe - fd)
    assert err[0] == pytest.approx(3.0, abs=1e-9)  # Fd(0) = 3 N, first contact Fe(0) = 0
    assert err[-200:].mean() < 0.6 * err[:200].mean()
    assert np.all(np.isfinite(fe)) and fe.max() < 8.0


def test_the_sensor_is_the_true_force_plus_bounded_noise(adaptive_run):
    _, _, topics = adaptive_run
    fe = np.array([m.wrench.force.z for _, m in topics["/tissue/contact_wrench"]])
    raw = np.array([m.wrench.force.z for _, m in topics["/force_sensor/wrench_raw"]])
    noise = raw - fe
    assert np.abs(noise).max() <= 0.01 and noise.std() > 0.004


def test_the_tool_follows_the_tissue_on_x_and_y(adaptive_run):
    _, _, topics = adaptive_run
    tool = np.array([[m.pose.position.x, m.pose.position.y] for _, m in topics["/d2m2/ee_pose"]])
    tissue = np.array([[m.pose.position.x, m.pose.position.y] for _, m in topics["/tissue/pose"]])
    assert np.abs(tool - tissue)[-500:].max() < 5e-4  # within 0.5 mm while the tissue moves mm


def test_parameters_and_run_options_travel_with_the_bag(adaptive_run):
    bag, _, topics = adaptive_run
    custom = custom_data(bag)
    params, run = custom["kb.parameters"], custom["kb.run"]
    assert set(params) == {n.name for n in NODES}
    assert params["tissue_sim"]["seed"] == 7 and params["d2m2_plant"]["duration"] == DURATION
    assert params["adaptive_force_controller"]["L3"] == 1.5
    assert run["controller"] == "adaptive" and run["rate"] == RATE
    theta = [m.data for _, m in topics["/adaptive_force_controller/parameter_estimates"]]
    assert list(theta[0]) == pytest.approx([0.04, 0.5, 50.0]) and list(theta[-1]) != list(theta[0])
