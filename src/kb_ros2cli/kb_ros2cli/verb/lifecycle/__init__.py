"""kb_lifecycle: `ros2 lifecycle` for this suite's managed nodes (the ros2 CLI is not on PyPI),
over the standard lifecycle services of a running node.

    kb_lifecycle nodes                      the graph's managed nodes
    kb_lifecycle get NODE                   the node's current state (unconfigured, inactive, active, ...)
    kb_lifecycle list NODE                  the transitions it can take from there
    kb_lifecycle set NODE TRANSITION        configure | activate | deactivate | cleanup | shutdown

The managed nodes are force_filter and adaptive_force_controller; deactivating the controller
latches its safe stop (retract, then hold), which activate does not clear: cleanup, configure and
activate start force tracking afresh. shutdown is the transition from the current state. NODE works with or without the leading slash; every
command takes --timeout SECONDS (default 5). Errors print one line `kb_lifecycle: error: ...` on
stderr and exit 1 (a refused transition names the node's state); bad arguments exit 2.
"""
from __future__ import annotations

import sys

from kb_ros2cli.api.tool import command_main
from kb_ros2cli.verb.lifecycle import get, nodes, set as set_verb
from kb_ros2cli.verb.lifecycle import list as list_verb

PROG = "kb_lifecycle"
VERBS = {"nodes": nodes, "get": get, "list": list_verb, "set": set_verb}


def main(argv=None) -> int:
    return command_main(PROG, __doc__, VERBS, argv)


if __name__ == "__main__":
    sys.exit(main())
