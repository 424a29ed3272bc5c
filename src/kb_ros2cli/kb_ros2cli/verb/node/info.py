"""kb_node info NODE: what the node publishes, subscribes to, serves and calls, with types (as
ros2 node info)."""
from __future__ import annotations

from kb_ros2cli.api.graph import require_node
from kb_ros2cli.api.tool import add_timeout, tool_node

HELP = "print a node's publishers, subscribers, services and clients"


def add_arguments(parser):
    parser.add_argument("node", metavar="NODE", help="node name, e.g. /adaptive_force_controller")
    add_timeout(parser, "the node to appear in the graph")


def section(title: str, names_and_types) -> list[str]:
    return [f"  {title}:"] + [f"    {name}: {', '.join(types)}" for name, types in sorted(names_and_types)]


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        name, ns = require_node(node, executor, args.node, args.timeout)
        lines = [f"{ns.rstrip('/')}/{name}"]
        lines += section("Subscribers", node.get_subscriber_names_and_types_by_node(name, ns))
        lines += section("Publishers", node.get_publisher_names_and_types_by_node(name, ns))
        lines += section("Service Servers", node.get_service_names_and_types_by_node(name, ns))
        lines += section("Service Clients", node.get_client_names_and_types_by_node(name, ns))
        print("\n".join(lines))
    return 0
