"""kb_lifecycle set NODE TRANSITION: trigger a transition (shutdown: from the current state)."""
from __future__ import annotations

from kb_ros2cli.api.lifecycle_client import TRANSITIONS, LifecycleClient
from kb_ros2cli.api.params import session
from kb_ros2cli.api.tool import add_timeout
from kb_ros2cli.verb.lifecycle.nodes import hint

HELP = "trigger a transition"


def add_arguments(parser):
    parser.add_argument("node", metavar="NODE", help="node name, e.g. /adaptive_force_controller")
    parser.add_argument("transition", choices=sorted(TRANSITIONS), metavar="TRANSITION",
                        help=f"one of {', '.join(TRANSITIONS)}")
    add_timeout(parser, "the node's lifecycle services")


def run(args) -> int:
    with session(args, LifecycleClient, hint) as (client, target):
        client.change(target, args.transition)
        print("Transitioning successful")
    return 0
