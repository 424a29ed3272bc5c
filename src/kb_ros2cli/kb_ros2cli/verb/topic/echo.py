"""kb_topic echo TOPIC [--once | -n N]: the topic's messages as YAML, `---` after each."""
from __future__ import annotations

import sys

from kb_ros2cli.api.graph import choose_qos, wait_for_publisher
from kb_ros2cli.api.messages import message_class, message_text
from kb_ros2cli.api.tool import add_timeout, tool_node

HELP = "print the messages of a topic"


def add_arguments(parser):
    parser.add_argument("topic", metavar="TOPIC")
    add_timeout(parser, "a publisher of TOPIC")
    parser.add_argument("--once", action="store_true", help="print one message and exit")
    parser.add_argument("-n", "--count", type=int, metavar="N", help="print N messages and exit")


def check(args):
    return "--count must be at least 1" if args.count is not None and args.count < 1 else None


def run(args) -> int:
    limit = 1 if args.once else args.count
    with tool_node(args.prog) as (node, executor):
        cls = message_class(wait_for_publisher(node, executor, args.topic, args.timeout))
        printed = [0]

        def on_message(msg):
            if limit is not None and printed[0] >= limit:
                return
            sys.stdout.write(message_text(msg) + "---\n")
            sys.stdout.flush()
            printed[0] += 1

        node.create_subscription(cls, args.topic, on_message, choose_qos(node, args.topic, history=True))
        while limit is None or printed[0] < limit:
            executor.spin_once(timeout_sec=0.1)
    return 0
