"""A node's watch on its inputs' publishers (kb_common.publishers on the live graph).

`watch_inputs` checks every input topic's publishers at once, then each topic again every
ROUND_S (wall clock), one topic per tick of a timer of the node: a graph query costs about 0.12 ms
per topic (1.1 ms for the controller's 9, measured on the 2-core Xeon, 2026-12-17), so one tick
delays a 1 kHz period by a tenth of it rather than by a whole period. A foreign publisher is logged, listed on the node's /diagnostics
(level ERROR, node name and GID) and handed to `on_foreign`, where the node fails safe.
"""
from __future__ import annotations

import time
from typing import Callable

from kb_common.publishers import Foreign, Publisher, PublisherWatch

ROUND_S = 0.05  # s wall: each input topic's publishers are looked at every 50 periods at 1 kHz


def graph_publishers(node, topic: str) -> list[Publisher]:
    return [Publisher(i.node_name, i.node_namespace, bytes(i.endpoint_gid).hex())
            for i in node.get_publishers_info_by_topic(topic)]


def watch_inputs(node, topics, diagnostics=None, on_foreign: Callable[[Foreign], None] | None = None,
                 round_s: float = ROUND_S) -> PublisherWatch:
    watch = PublisherWatch(topics)
    names = list(watch.expected)
    turn = [0]

    def check(topic: str):
        for found in watch.check(topic, graph_publishers(node, topic), time.monotonic()):
            node.get_logger().error(f"foreign publisher on an input: {found.describe()}")
            if on_foreign is not None:
                on_foreign(found)
            if diagnostics is not None:
                diagnostics.foreign.append(found.describe())
                diagnostics.publish()  # now, not at the next 1 s tick

    def tick():
        check(names[turn[0] % len(names)])
        turn[0] += 1
    for topic in names:
        check(topic)
    node.create_timer(round_s / len(names), tick)
    return watch
