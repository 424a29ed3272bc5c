"""kb_node, kb_topic (info, type, bw, pub) and kb_service against a ros2run-started node."""
from __future__ import annotations

import math
import re

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from cli_calls import error, ok, parallel, settled
from node_procs import BIN
from sim_clock import clock  # noqa: F401 - the fixture: /clock from this test, 1 ms of sim time per tick

pytestmark = pytest.mark.process

REF = "force_reference"


def fd(t: float) -> float:
    """Fd(t) of force_reference with its defaults (eq. 26)."""
    return 3.0 + 1.2 * math.sin(1.5 * t) + 0.5 * math.sin(t) + 0.8 * math.sin(2.0 * t)


@pytest.fixture
def reference(procs, clock):  # noqa: F811
    """ros2run force_reference, driven by the test's /clock: it publishes Fd at each new stamp."""
    node = procs.node("ros2run", "kb_force_control", REF)
    assert "offset" in ok(procs.run("kb_param", "list", REF, "--timeout", "20")).split()
    return node


def test_node_topic_and_service_verbs_see_the_graph(procs, reference):
    # what lists the graph: polled until the node, its endpoints and its services are all seen
    nodes, info, topic_info, topic_type, services = settled(
        procs, (["kb_node", "list", "--wait", "3.5"], lambda out: f"/{REF}" in out.split(), f"/{REF} listed"),
        (["kb_node", "info", "/" + REF, "--timeout", "20"],
         lambda out: all(x in out for x in ("/clock:", "/force_reference/rate:", f"/{REF}/set_parameters:")),
         "its subscriber, publishers and services"),
        (["kb_topic", "info", "/force_reference", "-v", "--timeout", "20"], lambda out: "Publisher count: 1\n" in out,
         "the publisher of /force_reference"),
        (["kb_topic", "type", "/clock"], lambda out: out.strip() != "", "the type of /clock"),
        (["kb_service", "list", "-t", "--wait", "3.5"], lambda out: f"/{REF}/get_parameters " in out,
         "its parameter services"))
    bw, echo, service_type, call, bad_call_type, no_node, no_service, bad_field = parallel(
        procs, ["kb_topic", "bw", "/force_reference", "-n", "10", "--timeout", "20"],
        ["kb_topic", "echo", "/force_reference", "--once", "--timeout", "20"],
        ["kb_service", "type", f"/{REF}/get_parameters", "--timeout", "20"],
        ["kb_service", "call", f"/{REF}/get_parameters", "rcl_interfaces/srv/GetParameters", "{names: [offset]}",
         "--timeout", "20"],
        ["kb_service", "call", f"/{REF}/get_parameters", "lifecycle_msgs/srv/GetState", "--timeout", "20"],
        ["kb_node", "info", "/nobody", "--timeout", "1"], ["kb_service", "call", "/nothing", "std_srvs/srv/Empty",
                                                            "--timeout", "1"],
        ["kb_topic", "pub", "/x", "geometry_msgs/msg/WrenchStamped", "{wrench: {force: {w: 1}}}", "--once"])

    assert f"/{REF}" in ok(nodes).split() and not any(n.startswith("/_") for n in ok(nodes).split())
    text = ok(info)
    assert text.startswith(f"/{REF}\n  Subscribers:\n    /clock: rosgraph_msgs/msg/Clock\n")
    publishers = text.split("  Publishers:\n")[1].split("  Service Servers:")[0]
    assert "    /force_reference: geometry_msgs/msg/WrenchStamped" in publishers
    assert "    /force_reference/rate: geometry_msgs/msg/WrenchStamped" in publishers
    assert f"    /{REF}/set_parameters: rcl_interfaces/srv/SetParameters" in text.split("  Service Servers:\n")[1]

    text = ok(topic_info)
    assert text.startswith("Type: geometry_msgs/msg/WrenchStamped\n\nPublisher count: 1\n")
    assert f"Node name: {REF}" in text and "Endpoint type: PUBLISHER" in text
    assert "Reliability: RELIABLE" in text and "Durability: TRANSIENT_LOCAL" in text  # LOOP_QOS
    assert ok(topic_type) == "rosgraph_msgs/msg/Clock\n"

    rate = re.search(r"^([\d.]+) (B|KB|MB)/s from 10 messages\n\tMessage size mean: (\d+) B min: \d+ B max: \d+ B$",
                     ok(bw), re.M)
    assert rate and int(rate.group(3)) == len(serialize_message(WrenchStamped(header=Header(frame_id="world")))), ok(bw)

    body = yaml.safe_load(ok(echo).split("---")[0])
    t = body["header"]["stamp"]["sec"] + body["header"]["stamp"]["nanosec"] * 1e-9
    assert body["wrench"]["force"]["z"] == pytest.approx(fd(t))

    listing = ok(services).splitlines()
    assert f"/{REF}/get_parameters [rcl_interfaces/srv/GetParameters]" in listing
    assert ok(service_type) == "rcl_interfaces/srv/GetParameters\n"
    response = yaml.safe_load(ok(call).split("response:\n")[1])
    assert response["values"][0]["double_value"] == 3.0 and response["values"][0]["type"] == 3

    error(bad_call_type, f"service /{REF}/get_parameters is a rcl_interfaces/srv/GetParameters, not a "
                         "lifecycle_msgs/srv/GetState")
    error(no_node, "node /nobody is not in the graph within 1 s")
    error(no_service, "service /nothing does not exist within 1 s")
    error(bad_field, "WrenchStamped.wrench.force has no field 'w'")


def test_topic_pub_once_reaches_a_subscriber_and_bad_arguments_are_refused(procs):
    echo = procs.start([BIN / "kb_topic", "echo", "/kb_test/wrench", "--once", "--timeout", "30"])
    sent = ok(procs.run("kb_topic", "pub", "/kb_test/wrench", "geometry_msgs/WrenchStamped",
                        "{header: {frame_id: world}, wrench: {force: {z: 2}}}", "--once", "--wait-matching", "30"))
    assert sent.startswith("publishing #1: geometry_msgs.msg.WrenchStamped(")
    out, err = echo.communicate(timeout=30)
    assert echo.returncode == 0, err
    body = yaml.safe_load(out.split("---")[0])
    assert body["header"]["frame_id"] == "world" and body["wrench"]["force"]["z"] == 2.0  # an int for a double
    for args, message in ((["-r", "0"], "--rate must be a positive"), (["-t", "0"], "--times must be at least 1")):
        bad = procs.run("kb_topic", "pub", "/x", "std_msgs/msg/String", "{data: a}", *args)
        assert bad.returncode == 2 and message in bad.stderr, bad.stderr
    error(procs.run("kb_topic", "pub", "/x", "std_msgs/msg/Nope", "--once"), "message type std_msgs/msg/Nope is not installed")
    error(procs.run("kb_topic", "pub", "/x", "std_msgs/msg/String", "{data: [1, 2]}", "--once"), "String.data cannot be")
