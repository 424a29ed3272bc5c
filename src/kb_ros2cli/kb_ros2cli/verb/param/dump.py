"""kb_param dump NODE [--output FILE]: the node's parameters as a parameter file."""
from __future__ import annotations

import sys

from kb_ros2cli.api.params import add_node_argument, dump_text, session
from kb_ros2cli.api.tool import CliError

HELP = "print the node's parameters as a parameter file"


def add_arguments(parser):
    add_node_argument(parser)
    parser.add_argument("--output", "-o", metavar="FILE", help="write the YAML to FILE instead of stdout")


def run(args) -> int:
    with session(args) as (client, target):
        text = dump_text(target, client.dump(target))
    if not args.output:
        sys.stdout.write(text)
        return 0
    try:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as err:
        raise CliError(f"cannot write {args.output}: {err.strerror}") from None
    print(f"Saved parameters of {target} to {args.output}")
    return 0
