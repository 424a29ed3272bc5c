"""A node's watch on its inputs' publishers (kb_common.publishers on the live graph), asked of the
graph only when DDS matching changes.

A publisher can deliver to a node only once DDS has matched it with the node's subscription, and
the subscription's matched status counts every match ever made (total_count: a publisher that
replaces another between two looks is counted too). Reading that status costs about 1 µs; a graph
query (rclpy get_publishers_info_by_topic) about a hundred times more, and on a loaded machine
each query also waits for the CPU: asked of every input every 50 ms in every node, it would cost
the node pipeline a large share of its period (docs/PERFORMANCE.md). So every
ROUND_S (wall clock) each input's matched status is read, and a topic's publishers are asked of
the graph at start, after a new match, and every ROUND_S while the topic is unsettled: an endpoint
the graph has not named yet (kb_common.publishers waits UNNAMED_S for its name), or fewer
publishers listed than matched (the graph's discovery data may come after the match). A publisher
whose QoS never matches the node's subscription (it cannot deliver to it) is not looked for.
A foreign publisher is logged, listed on the node's /diagnostics (level ERROR, node name and GID)
and handed to `on_foreign`, where the node fails safe.

kb_run also holds a NameWatch, ticked from its main thread every ROUND_S (the spin thread's timers
come late when the loop keeps it busy: 0.3 to 0.7 s after the graph knew a squatter): the suite's
node names and their parameter and lifecycle services, each of which must have one holder. Each
tick reads the graph's node names (about 20 µs); a second node under a suite name is a squatter. A service's
servers are counted (about 0.1 ms a count) all at once when the node names change, and one
service per round otherwise (a plain DDS participant serving a suite service has no node name).
Before a run starts, `squatters` finds anything already holding a suite name, topic or service;
kb_run also ticks the NameWatch once more at the end of a run.
"""
from __future__ import annotations

import time
from collections import Counter
from typing import Callable

from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from kb_common.publishers import UNKNOWN, Foreign, Publisher, PublisherWatch, participant, prefix_pid

ROUND_S = 0.05  # s wall between two looks at the inputs' matched status (50 periods at 1 kHz)
DISCOVERY_S = 1.0  # s wall kb_run looks for squatters before it starts (on an idle machine discovery on
# localhost takes < 1 ms; on the loaded one, more than 0.3 s was seen; the run's own watch catches a later one)
PARAMETER_SERVICES = ("describe_parameters", "get_parameter_types", "get_parameters", "list_parameters",
                      "set_parameters", "set_parameters_atomically")
LIFECYCLE_SERVICES = ("change_state", "get_state", "get_available_states", "get_available_transitions",
                      "get_transition_graph")


def graph_publishers(node, topic: str) -> list[Publisher]:
    return [Publisher(i.node_name, i.node_namespace, bytes(i.endpoint_gid).hex())
            for i in node.get_publishers_info_by_topic(topic)]


def matched_status(subscription):
    """A handle whose take_event() gives the subscription's matched status, and its changes since
    the last take (rmw_matched_status_t: total_count_change counts the new matches)."""
    with subscription.handle:
        return _rclpy.EventHandle(subscription.handle, QoSSubscriptionEventType.RCL_SUBSCRIPTION_MATCHED)


class InputWatch:
    """`watch`: the PublisherWatch; `unsettled`: the topics looked at every tick; `tick()` every ROUND_S."""

    def __init__(self, node, topics, report: Callable[[Foreign], None]):
        self.node, self.report = node, report
        self.watch = PublisherWatch(topics)
        subs = {s.topic_name: s for s in node.subscriptions if s.topic_name in self.watch.expected}
        missing = sorted(set(self.watch.expected) - set(subs))
        if missing:  # the matched status is the node's own subscription's
            raise ValueError(f"{node.get_name()} watches {', '.join(missing)} without subscribing to it")
        self.subs = subs
        self.matched = {topic: matched_status(sub) for topic, sub in subs.items()}
        self.unsettled = set()
        for topic in subs:
            self.check(topic)

    def check(self, topic: str):
        publishers = graph_publishers(self.node, topic)
        for found in self.watch.check(topic, publishers, time.monotonic()):
            self.report(found)
        unnamed = any(p.node == UNKNOWN and (topic, p.gid) not in self.watch.foreign for p in publishers)
        if unnamed or len(publishers) < self.subs[topic].get_publisher_count():
            self.unsettled.add(topic)
        else:
            self.unsettled.discard(topic)

    def tick(self):
        for topic, handle in self.matched.items():
            status = handle.take_event()
            if topic in self.unsettled or (status is not None and status.total_count_change):
                self.check(topic)


def suite_services(names, managed) -> tuple:
    """The parameter services of every node of `names`, and the lifecycle services of `managed`."""
    return tuple(f"/{n}/{s}" for n in names for s in PARAMETER_SERVICES) + tuple(
        f"/{n}/{s}" for n in managed for s in LIFECYCLE_SERVICES)


def node_counts(node) -> Counter:
    return Counter(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces())


class NameWatch:
    """Each of the suite's node `names` held by one node, each of `services` by one server;
    `report(description)` once per squatter found."""

    def __init__(self, node, names, services, report: Callable[[str], None]):
        self.node, self.report = node, report
        self.names, self.services = tuple("/" + n for n in names), tuple(services)
        self.found = set()
        self._counts, self._next = None, 0
        self.tick()

    def tick(self):
        counts = node_counts(self.node)
        for name in self.names:
            if counts[name] > 1:
                self._found(f"a second node named {name}")
        if counts != self._counts:
            self._counts, services = counts, self.services
        else:
            services, self._next = (self.services[self._next % len(self.services)],), self._next + 1
        for service in services:
            if self.node.count_services(service) > 1:
                self._found(f"a second server of {service}")

    def _found(self, description: str):
        if description not in self.found:
            self.found.add(description)
            self.report(description)


def squatters(node, names, topics, services, wait_s: float = DISCOVERY_S, pids=None) -> list[str]:
    """What already holds one of the suite's node `names`, an endpoint of `topics` or a server of
    `services` on node's domain, looked for during wait_s (node: the runner's own, not counted).
    With `pids` (the run's processes, low 16 bits, once its nodes are up): a second node or server
    under a suite name, and endpoints of processes that are not the run's."""
    own = 0 if pids is None else 1
    deadline = time.monotonic() + wait_s
    while True:
        counts = node_counts(node)
        counts[node.get_fully_qualified_name()] -= 1
        found = [f"a node named /{n}" for n in names if counts[f"/{n}"] > own]
        found += [f"{len(e)} endpoint(s) of {t}" for t in topics for e in [_strangers(node, t, pids)] if e]
        found += [f"a server of {s}" for s in services if node.count_services(s) > own]
        if found or time.monotonic() > deadline:
            return found
        time.sleep(ROUND_S)


def _strangers(node, topic: str, pids) -> list:
    """The publishers and subscribers of topic in no process of `pids` (None: every one)."""
    ends = node.get_publishers_info_by_topic(topic) + node.get_subscriptions_info_by_topic(topic)
    return [e for e in ends if pids is None or prefix_pid(participant(bytes(e.endpoint_gid).hex())) not in pids]


def watch_inputs(node, topics, diagnostics=None, on_foreign: Callable[[Foreign], None] | None = None,
                 round_s: float = ROUND_S) -> InputWatch:
    """Watch node's subscriptions on `topics` for foreign publishers."""
    def report(found: Foreign):
        node.get_logger().error(f"foreign publisher on an input: {found.describe()}")
        if on_foreign is not None:
            on_foreign(found)
        if diagnostics is not None:
            diagnostics.foreign.append(found.describe())
            diagnostics.publish()  # now, not at the next 1 s tick
    inputs = InputWatch(node, topics, report)
    node.create_timer(round_s, inputs.tick)
    return inputs
