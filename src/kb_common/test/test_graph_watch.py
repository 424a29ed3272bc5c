"""graph_watch on a live graph (rclpy nodes in this process, a domain of their own): the graph is
asked about an input only when its DDS matching changes, and a publisher that comes later, or that
replaces the suite's own under its name, is still named."""
import time

import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped

from kb_common import lean, topics
from kb_common.graph_watch import NameWatch, squatters, suite_services, watch_inputs
from kb_common.qos import LOOP_QOS

pytestmark = pytest.mark.process

DEADLINE_S = 60.0  # s wall: a bound for a failing test on a loaded machine, not a measured time


@pytest.fixture
def graph(ros_env):
    context = rclpy.Context()
    rclpy.init(context=context)
    nodes = []

    def node(name):
        nodes.append(rclpy.create_node(name, context=context))
        return nodes[-1]
    yield node
    for n in nodes:
        n.destroy_node()
    rclpy.shutdown(context=context)


def spin_until(nodes, done, what):
    deadline = time.monotonic() + DEADLINE_S
    lean.spin(nodes, until=lambda: done() or time.monotonic() > deadline)
    assert done(), f"not within {DEADLINE_S} s: {what}"


class CountingGraph:
    """Counts the node's graph queries (it still answers them)."""

    def __init__(self, node):
        self.calls, self._query = 0, node.get_publishers_info_by_topic
        node.get_publishers_info_by_topic = self

    def __call__(self, topic):
        self.calls += 1
        return self._query(topic)


def settled_watch(graph):
    """force_filter watching its raw force, tissue_sim publishing it, the watch settled on it."""
    sensor = graph("tissue_sim")
    sensor_pub = sensor.create_publisher(WrenchStamped, topics.WRENCH_RAW, LOOP_QOS)
    filt = graph("force_filter")
    filt.create_subscription(WrenchStamped, topics.WRENCH_RAW, lambda msg: None, LOOP_QOS)
    inputs = watch_inputs(filt, (topics.WRENCH_RAW,))
    spin_until([filt, sensor], lambda: (topics.WRENCH_RAW, "/tissue_sim") in inputs.watch.pinned and not inputs.unsettled,
               "tissue_sim named as the raw force's publisher")
    inputs.tick()  # takes any match not taken yet
    return sensor, sensor_pub, filt, inputs


def test_a_settled_input_costs_no_graph_query_and_a_later_publisher_is_named(graph):
    sensor, _, filt, inputs = settled_watch(graph)
    queries = CountingGraph(filt)
    for _ in range(3):
        inputs.tick()
    assert queries.calls == 0  # the matching did not change: nothing to ask the graph
    hostile = graph("hostile")
    hostile.create_publisher(WrenchStamped, topics.WRENCH_RAW, LOOP_QOS)
    spin_until([filt, sensor, hostile], lambda: inputs.watch.foreign, "the hostile publisher named")
    (found,) = inputs.watch.foreign.values()
    assert found.publisher.full_name == "/hostile" and queries.calls > 0


def test_a_publisher_that_replaces_the_suites_own_under_its_name_is_named(graph):
    sensor, sensor_pub, filt, inputs = settled_watch(graph)
    sensor.destroy_publisher(sensor_pub)
    sensor.create_publisher(WrenchStamped, topics.WRENCH_RAW, LOOP_QOS)  # as many matched as before
    spin_until([filt, sensor], lambda: inputs.watch.foreign, "the second publisher named /tissue_sim")
    (found,) = inputs.watch.foreign.values()
    assert found.publisher.full_name == "/tissue_sim" and "second publisher" in found.why


def test_a_second_node_under_a_suite_name_and_a_second_server_of_its_services_are_squatters(graph):
    """A node that took a suite node's name: before the run, `squatters` names it; during the run,
    the NameWatch names the second node and the second server of its parameter services."""
    runner = graph("kb_run")
    squatter = graph("force_filter")
    services = suite_services(["force_filter"], ["force_filter"])
    found = squatters(runner, ["force_filter", "kb_run"], [topics.WRENCH_RAW], services, wait_s=DEADLINE_S)
    assert "a node named /force_filter" in found and "a server of /force_filter/get_parameters" in found
    assert not any("kb_run" in f for f in found)  # the runner itself
    assert not any(topics.WRENCH_RAW in f for f in found)
    squatter.create_subscription(WrenchStamped, topics.WRENCH_RAW, lambda msg: None, LOOP_QOS)
    assert "1 endpoint(s) of /force_sensor/wrench_raw" in squatters(
        runner, [], [topics.WRENCH_RAW], [], wait_s=DEADLINE_S)

    reports = []
    names = NameWatch(runner, ["force_filter"], services, reports.append)
    names.tick()
    assert reports == []  # one holder of each
    graph("force_filter")  # the suite's own comes up beside it
    spin_until([runner], lambda: names.tick() or "a second server of /force_filter/get_parameters" in reports,
               "the squatter named")
    assert reports[0] == "a second node named /force_filter"
    names.tick()
    assert len(reports) == len(set(reports))  # each once
