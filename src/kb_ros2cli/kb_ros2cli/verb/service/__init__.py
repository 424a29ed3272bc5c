"""kb_service: `ros2 service` for this suite (the ros2 CLI is not on PyPI).

    kb_service list [-t]                    the graph's services (with their types)
    kb_service type SERVICE                 a service's type
    kb_service call SERVICE TYPE [YAML]     call it with a request whose fields YAML gives; print the response

Uses the environment's ROS_DOMAIN_ID. A service that is not there, or does not answer within
--timeout, is an error (exit 1).
"""
from __future__ import annotations

import sys

from kb_ros2cli.api.tool import command_main
from kb_ros2cli.verb.service import call, type as type_verb
from kb_ros2cli.verb.service import list as list_verb

PROG = "kb_service"
VERBS = {"list": list_verb, "type": type_verb, "call": call}


def main(argv=None) -> int:
    return command_main(PROG, __doc__, VERBS, argv)


if __name__ == "__main__":
    sys.exit(main())
