"""kb_param list NODE: the node's parameter names."""
from __future__ import annotations

from kb_ros2cli.api.params import add_node_argument, session

HELP = "list the node's parameter names"
add_arguments = add_node_argument


def run(args) -> int:
    with session(args) as (client, target):
        for name in client.list(target):
            print(f"  {name}")
    return 0
