"""kb_node: `ros2 node` for this suite (the ros2 CLI is not on PyPI).

    kb_node list                 the nodes of the graph (the tools' own hidden nodes left out)
    kb_node info NODE            its publishers, subscribers, service servers and clients, with types

Uses the environment's ROS_DOMAIN_ID. A node not in the graph within --timeout is an error (exit 1).
"""
from __future__ import annotations

import sys

from kb_ros2cli.api.tool import command_main
from kb_ros2cli.verb.node import info
from kb_ros2cli.verb.node import list as list_verb

PROG = "kb_node"
VERBS = {"list": list_verb, "info": info}


def main(argv=None) -> int:
    return command_main(PROG, __doc__, VERBS, argv)


if __name__ == "__main__":
    sys.exit(main())
