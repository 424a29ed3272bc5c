"""kb_lifecycle list NODE: the transitions the node can take from its current state."""
from __future__ import annotations

from kb_ros2cli.api.lifecycle_client import LifecycleClient
from kb_ros2cli.api.params import add_node_argument, session
from kb_ros2cli.verb.lifecycle.nodes import hint

HELP = "list the transitions the node can take now"


def add_arguments(parser):
    add_node_argument(parser, "lifecycle")


def run(args) -> int:
    with session(args, LifecycleClient, hint) as (client, target):
        for t in client.transitions(target):
            print(f"- {t.transition.label} [{t.transition.id}]\n\tStart: {t.start_state.label}\n"
                  f"\tGoal: {t.goal_state.label}")
    return 0
