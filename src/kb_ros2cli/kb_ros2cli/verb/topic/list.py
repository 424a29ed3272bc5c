"""kb_topic list [-t]: the topics of the graph."""
from __future__ import annotations

from kb_ros2cli.api.graph import add_wait, discover, topic_types
from kb_ros2cli.api.tool import tool_node

HELP = "list the topics of the graph"


def add_arguments(parser):
    parser.add_argument("-t", "--show-types", action="store_true", help="also print each topic's type")
    add_wait(parser)


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        discover(node, executor, max(0.0, args.wait))
        for name, types in sorted(topic_types(node).items()):
            print(f"{name} [{', '.join(types)}]" if args.show_types else name, flush=True)
    return 0
