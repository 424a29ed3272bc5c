"""kb_service list [-t]: the graph's services."""
from __future__ import annotations

from kb_ros2cli.api.graph import add_wait, discover, service_types
from kb_ros2cli.api.tool import tool_node

HELP = "list the services of the graph"


def add_arguments(parser):
    parser.add_argument("-t", "--show-types", action="store_true", help="also print each service's type")
    add_wait(parser)


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        discover(node, executor, max(0.0, args.wait))
        for name, types in sorted(service_types(node).items()):
            print(f"{name} [{', '.join(types)}]" if args.show_types else name, flush=True)
    return 0
