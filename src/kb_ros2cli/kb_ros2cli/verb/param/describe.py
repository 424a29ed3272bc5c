"""kb_param describe NODE NAME: a parameter's descriptor."""
from __future__ import annotations

from kb_ros2cli.api.params import add_node_argument, describe_text, session

HELP = "print a parameter's descriptor"


def add_arguments(parser):
    add_node_argument(parser)
    parser.add_argument("name", metavar="NAME")


def run(args) -> int:
    with session(args) as (client, target):
        print(describe_text(client.descriptor(target, args.name)))
    return 0
