"""kb_param and kb_topic (ros2 param / ros2 topic of this suite) against real running nodes."""
from __future__ import annotations

import re
import signal
import threading
import time

import pytest
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock

from conftest import BIN, next_domain, wait_for
from kb_common.qos import LOOP_QOS

CTRL = "adaptive_force_controller"


def kb(procs, tool, *args, timeout=30.0):
    return procs.run(tool, *args, timeout=timeout)


def start_controller(procs, *args, env=None):
    """Start the controller and wait until its parameter services answer (kb_param list)."""
    proc = procs.start([BIN / "ros2run", "kb_force_control", CTRL, *args], env=env or procs.env)
    listing = procs.start([BIN / "kb_param", "list", CTRL, "--timeout", "20"], env=env or procs.env)
    out, err = listing.communicate(timeout=40)
    assert listing.returncode == 0 and proc.poll() is None, err
    return proc, out


def ok(result):
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    return result.stdout


def error(result, *fragments):
    assert result.returncode == 1, (result.stdout, result.stderr)
    assert result.stderr.startswith("kb_param: error:") or result.stderr.startswith("kb_topic: error:"), result.stderr
    assert "Traceback" not in result.stderr and result.stderr.count("\n") == 1, result.stderr
    for fragment in fragments:
        assert fragment in result.stderr, result.stderr
    return result.stderr


def test_param_list_get_set_describe(procs):
    _, listing = start_controller(procs)
    names = listing.split()
    assert {"k", "a", "L1", "L2", "L3", "theta_hat_0", "regressor", "control_rate", "use_sim_time"} <= set(names)
    assert ok(kb(procs, "kb_param", "list", "/" + CTRL)).split() == names  # with the leading slash too

    assert ok(kb(procs, "kb_param", "get", CTRL, "k")) == "Double value is: 0.5\n"
    assert ok(kb(procs, "kb_param", "get", "/" + CTRL, "theta_hat_0", "--hide-type")) == "[0.04, 0.5, 50.0]\n"

    assert ok(kb(procs, "kb_param", "set", "/" + CTRL, "k", "0.8")) == "Set parameter successful\n"
    assert ok(kb(procs, "kb_param", "get", CTRL, "k", "--hide-type")) == "0.8\n"
    assert ok(kb(procs, "kb_param", "set", CTRL, "k", "1")) == "Set parameter successful\n"  # int for a double
    assert ok(kb(procs, "kb_param", "get", CTRL, "k")) == "Double value is: 1.0\n"
    ok(kb(procs, "kb_param", "set", CTRL, "regressor", "sliding"))
    assert ok(kb(procs, "kb_param", "get", CTRL, "regressor")) == "String value is: sliding\n"

    error(kb(procs, "kb_param", "set", CTRL, "k", "-1.0"), f"/{CTRL} refused k=-1.0", "out of range")
    error(kb(procs, "kb_param", "set", CTRL, "regressor", "other"), "not one of")
    error(kb(procs, "kb_param", "set", CTRL, "control_rate", "500"), "read-only")
    error(kb(procs, "kb_param", "set", CTRL, "k", "fast"), "refused k='fast'", "type")
    error(kb(procs, "kb_param", "get", CTRL, "k_typo"), f"node /{CTRL} has no parameter k_typo")
    error(kb(procs, "kb_param", "set", CTRL, "k_typo", "1.0"), "has no parameter k_typo")
    assert ok(kb(procs, "kb_param", "get", CTRL, "k", "--hide-type")) == "1.0\n"  # refusals changed nothing

    described = ok(kb(procs, "kb_param", "describe", CTRL, "k"))
    assert "Type: Double" in described and "Min value: 0.0" in described and "Max value: 100.0" in described
    assert "Read only: true" in ok(kb(procs, "kb_param", "describe", CTRL, "control_rate"))


def test_a_dump_starts_a_second_node_with_the_same_parameters(procs, tmp_path):
    start_controller(procs)
    ok(kb(procs, "kb_param", "set", CTRL, "k", "2"))
    ok(kb(procs, "kb_param", "set", CTRL, "L3", "2.5"))
    path = tmp_path / "dump.yaml"
    ok(kb(procs, "kb_param", "dump", CTRL, "--output", path))
    printed = ok(kb(procs, "kb_param", "dump", "/" + CTRL))
    assert printed == path.read_text()
    doc = yaml.safe_load(printed)
    params = doc[f"/{CTRL}"]["ros__parameters"]
    assert params["k"] == 2.0 and params["L3"] == 2.5 and params["theta_hat_0"] == [0.04, 0.5, 50.0]
    assert "start_type_description_service" not in params and "use_sim_time" in params

    # The same node name in a domain of its own, started from the dump.
    other = dict(procs.env, ROS_DOMAIN_ID=next_domain())
    second, _ = start_controller(procs, "--ros-args", "--params-file", path, env=other)
    dump2 = procs.start([BIN / "kb_param", "dump", CTRL], env=other)
    out, err = dump2.communicate(timeout=30)
    assert dump2.returncode == 0, err
    assert yaml.safe_load(out) == doc
    assert second.poll() is None


def test_a_node_that_is_not_running_is_an_error_within_the_timeout(procs):
    start = time.monotonic()
    error(kb(procs, "kb_param", "get", "nobody", "k", "--timeout", "2"), "node /nobody does not answer")
    error(kb(procs, "kb_param", "dump", "/nobody", "--timeout", "1"), "node /nobody does not answer")
    error(kb(procs, "kb_topic", "echo", "/nothing", "--timeout", "1"), "topic /nothing", "no publisher")
    error(kb(procs, "kb_topic", "hz", "/nothing", "--timeout", "1"), "topic /nothing")
    assert time.monotonic() - start < 15.0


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


def test_topic_list_echo_hz_on_a_running_node(procs, clock):
    reference = procs.node("ros2run", "kb_force_control", "force_reference")
    echo = ok(kb(procs, "kb_topic", "echo", "/force_reference", "--once", "--timeout", "20"))
    assert echo.endswith("\n---\n") and echo.count("---") == 1
    body = yaml.safe_load(echo.split("---")[0])
    assert body["header"]["stamp"] == {"sec": 0, "nanosec": 0}  # the first message (transient local)
    assert body["wrench"]["force"]["z"] == pytest.approx(3.0)  # Fd(0) = 3.0 N
    assert re.search(r"^  force:\n    x: 0\.0\n    y: 0\.0\n    z: 3\.0$", echo, re.M)

    listing = ok(kb(procs, "kb_topic", "list", "-t"))
    assert "/force_reference [geometry_msgs/msg/WrenchStamped]" in listing.splitlines()
    assert "/clock [rosgraph_msgs/msg/Clock]" in listing.splitlines()
    assert "/force_reference/rate" in ok(kb(procs, "kb_topic", "list")).split()

    three = ok(kb(procs, "kb_topic", "echo", "/clock", "-n", "3"))
    assert three.count("---\n") == 3 and "clock:\n  sec: 0\n  nanosec:" in three

    hz = ok(kb(procs, "kb_topic", "hz", "/force_reference", "-n", "50"))
    wall = re.search(r"average rate: ([\d.]+) \(wall time", hz)
    stamps = re.search(r"average rate: ([\d.]+) \(header stamps", hz)
    assert wall and 20.0 < float(wall.group(1)) < 1000.0, hz  # ~100 Hz, loosely: CI machines are noisy
    assert stamps and float(stamps.group(1)) == pytest.approx(1000.0, rel=1e-3), hz  # 1 ms of sim time per tick
    assert "window: 49" in hz
    assert reference.poll() is None


def test_ctrl_c_ends_the_topic_tools_quietly(procs, clock):
    hz = procs.start([BIN / "kb_topic", "hz", "/clock"])
    first = wait_for(lambda: hz.stdout.readline(), 20.0, "kb_topic hz to print a rate")
    assert first.startswith("average rate:")
    hz.send_signal(signal.SIGINT)
    out, err = hz.communicate(timeout=10)
    assert hz.returncode == 0 and "Traceback" not in err, err
