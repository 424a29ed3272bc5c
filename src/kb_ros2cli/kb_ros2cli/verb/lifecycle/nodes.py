"""kb_lifecycle nodes: the graph's managed nodes (those serving ~/get_state of lifecycle_msgs)."""
from __future__ import annotations

from kb_common.topics import CONTROLLER
from kb_ros2cli.api.graph import add_wait, discover, service_types
from kb_ros2cli.api.tool import tool_node

HELP = "list the managed nodes of the graph"
MANAGED = ("force_filter", CONTROLLER)  # the suite's
GET_STATE = "lifecycle_msgs/srv/GetState"


def add_arguments(parser):
    add_wait(parser)


def hint(target: str) -> str:
    """Added to an error about a node that is not one of the suite's managed ones."""
    return "" if target.lstrip("/") in MANAGED else f" (the managed nodes are {', '.join(MANAGED)})"


def managed_nodes(node) -> list[str]:
    return sorted(name.removesuffix("/get_state") for name, types in service_types(node).items()
                  if name.endswith("/get_state") and GET_STATE in types)


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        discover(node, executor, max(0.0, args.wait))
        print("\n".join(managed_nodes(node)), flush=True)
    return 0
