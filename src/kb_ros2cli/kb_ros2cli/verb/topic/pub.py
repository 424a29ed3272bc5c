"""kb_topic pub TOPIC TYPE [YAML] [--once | -t N] [-r HZ]: publish a message, as ros2 topic pub.

The publisher offers reliable, transient-local QoS with a history of 10: that matches every
subscriber (the loop's LOOP_QOS readers want transient-local), and a subscriber that matches a
moment after a message was published still receives it. With --once or -t N the tool waits up to
--wait-matching seconds for a subscriber before the first message and stays --keep-alive seconds
after the last, so that it is delivered.
"""
from __future__ import annotations

import time

from kb_ros2cli.api.graph import spin_for
from kb_ros2cli.api.messages import from_yaml, message_class
from kb_ros2cli.api.tool import tool_node

HELP = "publish a message on a topic"


def add_arguments(parser):
    parser.add_argument("topic", metavar="TOPIC")
    parser.add_argument("msg_type", metavar="TYPE", help="e.g. geometry_msgs/msg/WrenchStamped")
    parser.add_argument("values", metavar="YAML", nargs="?", default="{}",
                        help="the message's fields as a YAML mapping (default: all defaults)")
    parser.add_argument("-r", "--rate", type=float, default=1.0, metavar="HZ", help="publish rate (default 1)")
    count = parser.add_mutually_exclusive_group()
    count.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    count.add_argument("-t", "--times", type=int, metavar="N", help="publish N messages and exit")
    parser.add_argument("--wait-matching", type=float, default=2.0, metavar="SECONDS",
                        help="with --once or -t: wait this long for a subscriber first (default 2)")
    parser.add_argument("--keep-alive", type=float, default=0.5, metavar="SECONDS",
                        help="with --once or -t: stay this long after the last message (default 0.5)")
    parser.add_argument("-p", "--print", type=int, default=1, metavar="N", dest="print_nth",
                        help="print every N-th message published (0: none; default 1)")


def check(args):
    if not 0 < args.rate < float("inf"):
        return "--rate must be a positive number of messages per second"
    if args.times is not None and args.times < 1:
        return "--times must be at least 1"
    if not (args.wait_matching >= 0 and args.keep_alive >= 0):
        return "--wait-matching and --keep-alive must be >= 0"
    return None


def run(args) -> int:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    cls = message_class(args.msg_type)
    msg = from_yaml(cls, args.values)
    limit = 1 if args.once else args.times
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with tool_node(args.prog) as (node, executor):
        publisher = node.create_publisher(cls, args.topic, qos)
        if limit is not None:
            deadline = time.monotonic() + args.wait_matching
            while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
        sent, period, due = 0, 1.0 / args.rate, time.monotonic()
        while limit is None or sent < limit:
            publisher.publish(msg)
            sent += 1
            if args.print_nth and sent % args.print_nth == 0:
                print(f"publishing #{sent}: {msg!r}", flush=True)
            due += period
            if limit is None or sent < limit:
                spin_for(executor, max(0.0, due - time.monotonic()))
        spin_for(executor, args.keep_alive)
    return 0
