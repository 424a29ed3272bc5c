"""kb_topic type TOPIC: the topic's type (each, when endpoints disagree)."""
from __future__ import annotations

from kb_ros2cli.api.graph import wait_for_topic
from kb_ros2cli.api.tool import add_timeout, tool_node

HELP = "print the type of a topic"


def add_arguments(parser):
    parser.add_argument("topic", metavar="TOPIC")
    add_timeout(parser, "the topic to appear in the graph")


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        print("\n".join(wait_for_topic(node, executor, args.topic, args.timeout)))
    return 0
