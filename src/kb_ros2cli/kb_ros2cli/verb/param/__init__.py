"""kb_param: `ros2 param` for this suite (the ros2 CLI is not on PyPI), over the standard
parameter services of a running node.

    kb_param list NODE                 names of the node's parameters
    kb_param get NODE NAME [--hide-type]
    kb_param set NODE NAME VALUE       VALUE is YAML: 1.5, [1.0, 2.0], true, reference
    kb_param describe NODE NAME        description, type, constraints, read-only
    kb_param dump NODE [--output FILE] YAML usable as --ros-args --params-file FILE
    kb_param load NODE FILE            set the node's parameters from a parameter file, live

NODE works with or without the leading slash. Every command takes --timeout SECONDS (default 5):
a node that does not answer within it is an error. Errors print one line
`kb_param: error: ...` on stderr and exit 1; a refused set prints the node's reason (load: every
refused parameter, named); bad arguments exit 2.
"""
from __future__ import annotations

import sys

from kb_ros2cli.api.tool import command_main
from kb_ros2cli.verb.param import describe, dump, get, load, set as set_verb
from kb_ros2cli.verb.param import list as list_verb

PROG = "kb_param"
VERBS = {"list": list_verb, "get": get, "set": set_verb, "describe": describe, "dump": dump, "load": load}


def main(argv=None) -> int:
    return command_main(PROG, __doc__, VERBS, argv)


if __name__ == "__main__":
    sys.exit(main())
