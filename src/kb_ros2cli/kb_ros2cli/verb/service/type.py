"""kb_service type SERVICE: its type."""
from __future__ import annotations

from kb_ros2cli.api.graph import wait_for_service_type
from kb_ros2cli.api.tool import add_timeout, tool_node

HELP = "print the type of a service"


def add_arguments(parser):
    parser.add_argument("service", metavar="SERVICE")
    add_timeout(parser, "the service to appear in the graph")


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        print(wait_for_service_type(node, executor, args.service, args.timeout))
    return 0
