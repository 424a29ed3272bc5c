"""kb_lifecycle get NODE: the node's current state."""
from __future__ import annotations

from kb_ros2cli.api.lifecycle_client import LifecycleClient
from kb_ros2cli.api.params import add_node_argument, session
from kb_ros2cli.verb.lifecycle.nodes import hint

HELP = "print the node's current state"


def add_arguments(parser):
    add_node_argument(parser, "lifecycle")


def run(args) -> int:
    with session(args, LifecycleClient, hint) as (client, target):
        print(client.state(target))
    return 0
