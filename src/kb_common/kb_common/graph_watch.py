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
"""
from __future__ import annotations

import time
from typing import Callable

from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from kb_common.publishers import UNKNOWN, Foreign, Publisher, PublisherWatch

ROUND_S = 0.05  # s wall between two looks at the inputs' matched status (50 periods at 1 kHz)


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
