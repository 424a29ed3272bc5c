"""kb_param get NODE NAME [--hide-type]: a parameter's value."""
from __future__ import annotations

from kb_ros2cli.api.params import add_node_argument, format_value, plain, session, type_name

HELP = "print a parameter's value"


def add_arguments(parser):
    add_node_argument(parser)
    parser.add_argument("name", metavar="NAME")
    parser.add_argument("--hide-type", action="store_true", help="print the value only")


def run(args) -> int:
    with session(args) as (client, target):
        value, ptype = client.get_one(target, args.name)
        text = format_value(plain(value))
        print(text if args.hide_type else f"{type_name(ptype)} value is: {text}")
    return 0
