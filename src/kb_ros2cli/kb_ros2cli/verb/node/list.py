"""kb_node list: the graph's nodes, one full name a line."""
from __future__ import annotations

from kb_ros2cli.api.graph import add_wait, discover, visible_nodes
from kb_ros2cli.api.tool import tool_node

HELP = "list the nodes of the graph"


def add_arguments(parser):
    parser.add_argument("-c", "--count-nodes", action="store_true", help="print only the number of nodes")
    add_wait(parser)


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        discover(node, executor, max(0.0, args.wait))
        names = visible_nodes(node)
        print(len(names) if args.count_nodes else "\n".join(names), flush=True)
    return 0
