"""kb_bag play BAG [--rate R] [--topics T ...] [--clock [HZ]] [--loop]: republish a bag's messages
at their recorded pace (times --rate), as ros2 bag play.

Each topic is published with the QoS its publishers offered at recording (kb_ros2cli.api.bag.
playback_qos). --clock publishes the bag's time on /clock (rosgraph_msgs/Clock, reliable and
transient-local: the suite's force_reference and rclpy's use_sim_time time source both match it)
HZ times per wall second (default 40, as ros2 bag play) and before the first message, so that
nodes with use_sim_time follow the bag; the bag's own /clock is then not replayed. Ctrl-C stops
the play (exit 0).
"""
from __future__ import annotations

import sys
import time

from kb_common.topics import CLOCK
from kb_ros2cli.api.bag import NS, open_reader, playback_qos
from kb_ros2cli.api.graph import spin_for
from kb_ros2cli.api.messages import message_class
from kb_ros2cli.api.tool import CliError, tool_node

HELP = "republish a bag's messages"
CLOCK_HZ = 40.0
SETTLE_S = 0.5  # s wall for the last reliable messages to be delivered before the publishers go


def add_arguments(parser):
    parser.add_argument("bag", metavar="BAG", help="a bag directory, or its .mcap/.db3 file")
    parser.add_argument("-r", "--rate", type=float, default=1.0, metavar="R", help="speed factor (default 1)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics")
    parser.add_argument("--clock", type=float, nargs="?", const=CLOCK_HZ, metavar="HZ",
                        help=f"publish the bag's time on /clock, HZ per second (default {CLOCK_HZ:g})")
    parser.add_argument("-l", "--loop", action="store_true", help="play the bag again and again")


def check(args):
    if not 0 < args.rate < float("inf"):
        return "--rate must be a positive number"
    if args.clock is not None and not 0 < args.clock < float("inf"):
        return "--clock must be a positive number of messages per second"
    return None


def _publishers(node, reader, args) -> dict:
    """{connection id: publisher} of the topics to play; CliError naming topics the bag lacks."""
    topics = {c.topic for c in reader.connections}
    missing = sorted(set(args.topics or ()) - topics)
    if missing:
        raise CliError(f"the bag {args.bag} has no topic {', '.join(missing)} (see kb_bag info)")
    chosen = [c for c in reader.connections if (args.topics is None or c.topic in args.topics)
              and not (args.clock is not None and c.topic == CLOCK)]
    if args.clock is not None and CLOCK in topics:
        print(f"kb_bag: the bag's {CLOCK} is not replayed: --clock publishes the bag's time", file=sys.stderr)
    publishers = {}
    for c in chosen:
        publishers[c.id] = node.create_publisher(message_class(c.msgtype), c.topic,
                                                 playback_qos(c.topic, c.ext.offered_qos_profiles))
    if not publishers:
        raise CliError(f"nothing to play from {args.bag}")
    return publishers


class Clock:
    """/clock at hz per wall second, carrying the bag time of the message about to be published."""

    def __init__(self, node, hz):
        from kb_common.qos import LOOP_QOS
        from rosgraph_msgs.msg import Clock as ClockMsg

        self.msg = ClockMsg()
        self.pub = node.create_publisher(ClockMsg, CLOCK, LOOP_QOS) if hz else None
        self.period, self.next = (1.0 / hz if hz else 0.0), 0.0

    def tick(self, bag_ns: int, now: float):
        if self.pub is None or now < self.next:
            return
        self.msg.clock.sec, self.msg.clock.nanosec = divmod(bag_ns, NS)
        self.pub.publish(self.msg)
        self.next = max(self.next + self.period, now)


def play_once(reader, publishers, clock, rate: float) -> int:
    """One pass over the bag in log-time order; the number of messages published."""
    connections = [c for c in reader.connections if c.id in publishers]
    start_wall = first_ns = None
    sent = 0
    for conn, ns, data in reader.messages(connections=connections):
        if start_wall is None:
            start_wall, first_ns = time.monotonic(), ns
        due = start_wall + (ns - first_ns) / NS / rate
        while (ahead := due - time.monotonic()) > 0.0005:
            clock.tick(ns, time.monotonic())
            time.sleep(min(ahead, clock.period or ahead, 0.05))
        clock.tick(ns, time.monotonic())
        publishers[conn.id].publish(data)
        sent += 1
    return sent


def run(args) -> int:
    reader = open_reader(args.bag)
    try:
        with tool_node(args.prog) as (node, executor):
            publishers = _publishers(node, reader, args)
            clock = Clock(node, args.clock)
            while play_once(reader, publishers, clock, args.rate) and args.loop:
                pass
            spin_for(executor, SETTLE_S)
    finally:
        reader.close()
    return 0
