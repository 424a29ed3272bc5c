"""kb_param set NODE NAME VALUE: set a parameter live (VALUE parsed as YAML); a refusal prints the
node's reason."""
from __future__ import annotations

from kb_ros2cli.api.params import add_node_argument, parse_value, session

HELP = "set a parameter (VALUE is parsed as YAML)"


def add_arguments(parser):
    add_node_argument(parser)
    parser.add_argument("name", metavar="NAME")
    parser.add_argument("value", metavar="VALUE")


def run(args) -> int:
    with session(args) as (client, target):
        client.set_as(target, args.name, parse_value(args.value))
        print("Set parameter successful")
    return 0
