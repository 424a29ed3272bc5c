"""kb_lifecycle: `ros2 lifecycle` for this suite's managed nodes (the ros2 CLI is not on PyPI),
over the standard lifecycle services of a running node.

    kb_lifecycle get NODE                   the node's current state (unconfigured, inactive, active, ...)
    kb_lifecycle set NODE TRANSITION        configure | activate | deactivate | cleanup | shutdown

The managed nodes are force_filter and adaptive_force_controller; deactivating the controller
latches its safe stop (retract, then hold) for the run: neither activate nor cleanup, configure
and activate clears it (docs/SAFETY.md); a new run is the way back to tracking. shutdown is the transition from the current state. NODE works with or without the leading slash; every
command takes --timeout SECONDS (default 5). Errors print one line `kb_lifecycle: error: ...` on
stderr and exit 1 (a refused transition names the node's state); bad arguments exit 2.
"""
from __future__ import annotations

import argparse
import sys

from kb_bringup.cli import CliError, service_tool, tool_node
from kb_bringup.lifecycle_client import TRANSITIONS

PROG = "kb_lifecycle"
MANAGED = ("force_filter", "adaptive_force_controller")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                     epilog=__doc__.split("\n\n", 2)[2],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, text in (("get", "print the node's current state"), ("set", "trigger a transition")):
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("node", metavar="NODE", help="node name, e.g. /adaptive_force_controller")
        if name == "set":
            p.add_argument("transition", choices=sorted(TRANSITIONS), metavar="TRANSITION",
                           help=f"one of {', '.join(TRANSITIONS)}")
        p.add_argument("--timeout", type=float, default=5.0, metavar="SECONDS",
                       help="how long to wait for the node's lifecycle services (default 5)")
    return parser


def _run(args) -> int:
    from kb_bringup.lifecycle_client import LifecycleClient
    from kb_bringup.param_client import ParamError, node_path

    with tool_node(PROG) as (node, executor):
        client = LifecycleClient(node, executor, timeout=args.timeout)
        target = node_path(args.node)
        try:
            if args.command == "get":
                print(client.state(target))
            else:
                client.change(target, args.transition)
                print("Transitioning successful")
        except ParamError as err:
            hint = "" if target.lstrip("/") in MANAGED else f" (the managed nodes are {', '.join(MANAGED)})"
            raise CliError(f"{err}{hint}") from None
        return 0


def main(argv=None) -> int:
    return service_tool(PROG, _parser(), _run, argv)


if __name__ == "__main__":
    sys.exit(main())
