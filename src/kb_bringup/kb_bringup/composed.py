"""kb_composed: every node of the suite in one process, spun in one wait set.

    kb_composed --ros-args --params-file SCENARIO.yaml [--params-file MORE.yaml] [-p NAME:=VALUE ...]

`-p NAME:=VALUE` sets NAME on every node that declares it (rcl applies -p to all the nodes of a
process); a name that no node declares is refused.

The same node classes, parameters, topics and services as the separate processes; DDS delivers
between them inside the one participant, without a process switch per hop. For the composed nodes
without kb_run (your own recorder, a real robot beside them); `kb_run --engine composed` builds the
same nodes in its own process, together with its recorder. Exit statuses as every node's
(kb_common.node_main); errors name the node that raised.
"""
from __future__ import annotations

import importlib
import sys

from kb_common import node_main, params
from kb_suite.suite import NODES

NAME = "kb_composed"


def node_class(path: str):
    module, cls = path.split(":")
    return getattr(importlib.import_module(module), cls)


def main(args=None):
    params.share_command_line(p.name for n in NODES for p in n.specs)
    sys.exit(node_main.run_nodes([node_class(n.node_class) for n in NODES], args, name=NAME, doc=__doc__))


if __name__ == "__main__":
    main()
